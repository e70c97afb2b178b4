<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="VehicleBody" guid="@GUID@"
  description="Longitudinal vehicle body: drive and brake torque at the wheels, rolling resistance f0(1+f1 v), aerodynamic drag, road grade; brake holds at rest"
  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="VehicleBody" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="m/s3"><BaseUnit m="1" s="-3"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="s/m"><BaseUnit s="1" m="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Events: shifts, mode changes, held at rest"/>
    <Category name="logStatusWarning" description="Warnings: clamped inputs"/>
    <Category name="logStatusError" description="Errors: illegal calls, bad values"/>
    <Category name="logAll" description="Everything, including debug detail"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="60" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="mass" valueReference="1" description="Vehicle mass (parallel-HEV paper: 980 kg conventional, 1130 kg hybrid; bus paper: 12000 kg)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="1" max="100000" start="1130.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_radius" valueReference="2" description="Tyre effective rolling radius" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.05" max="2" start="0.2876"/>
    </ScalarVariable>
    <ScalarVariable name="rotating_inertia" valueReference="3" description="Rotating inertia reflected to the wheels (adds rotating_inertia/wheel_radius^2 to the translating mass)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="10000" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="drag_area" valueReference="4" description="Drag area Cd*A (0.33 x 1.8 m2 for the car; 0.4 x 9.0 m2 for the bus)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="0" max="50" start="0.594"/>
    </ScalarVariable>
    <ScalarVariable name="air_density" valueReference="5" description="Air density" causality="parameter" variability="tunable" initial="exact">
      <Real unit="kg/m3" min="0" max="2" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_f0" valueReference="6" description="Rolling resistance coefficient at rest (paper eq. 1: 0.01)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="0.1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_f1" valueReference="7" description="Speed dependence of rolling resistance: f = f0 (1 + f1 |v|); 1/44.704 s/m is Gillespie's 1 + V_mph/100" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s/m" min="0" max="1" start="0.0223694"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="8" description="Gravitational acceleration" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="9.7" max="9.9" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="initial_speed" valueReference="9" description="Vehicle speed at the start time" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="-20" max="100" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="internal_step" valueReference="10" description="Fixed internal integration step (RK4); communication steps are split into equal sub-steps no longer than this" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-06" max="0.01" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="jerk_filter_time" valueReference="11" description="Time constant of the first-order filter on the differentiated acceleration (0 = raw backward difference over the internal step)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" max="1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="drive_torque" valueReference="12" description="Drive torque at the wheels, all driven wheels together (negative = engine braking or regeneration)" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="brake_torque" valueReference="13" description="Friction brake torque magnitude at the wheels, all wheels together; always opposes motion" causality="input" variability="continuous">
      <Real unit="N.m" min="0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="road_grade" valueReference="14" description="Road slope angle, positive uphill" causality="input" variability="continuous">
      <Real unit="rad" min="-0.5" max="0.5" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="speed" valueReference="15" description="Vehicle speed (negative = rolling backwards)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="acceleration" valueReference="16" description="Vehicle acceleration dv/dt" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="jerk" valueReference="17" description="Jerk: filtered derivative of the acceleration" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s3"/>
    </ScalarVariable>
    <ScalarVariable name="distance" valueReference="18" description="Distance travelled along the road (signed)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="tractive_force" valueReference="19" description="Drive force at the contact patches: drive_torque / wheel_radius" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_resistance_force" valueReference="20" description="Rolling resistance force magnitude f0 (1 + f1 |v|) m g cos(grade) while moving; the static part used at rest" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="aero_drag_force" valueReference="21" description="Aerodynamic drag 0.5 rho CdA v |v|" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="grade_force" valueReference="22" description="Climbing resistance m g sin(grade)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="brake_force" valueReference="23" description="Friction brake force actually acting (less than requested while held at rest)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="kinetic_energy" valueReference="24" description="Kinetic energy of translating and rotating masses" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="potential_energy" valueReference="25" description="Potential energy relative to the start position" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="dissipated_energy" valueReference="26" description="Work done by rolling resistance, aerodynamic drag and friction brakes" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="drive_work" valueReference="27" description="Work done by the drive torque" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="held" valueReference="28" description="True while the vehicle is at rest and held by brake and static rolling resistance" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="15"/>
      <Unknown index="16"/>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
