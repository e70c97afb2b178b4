<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Driver" guid="@GUID@"
  description="Drive-cycle driver: feed-forward wheel torque from the longitudinal dynamics (parallel-HEV paper eqs. 5-8) plus a PI speed loop with anti-windup, split into accelerator and brake demands; discrete-time"
  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="Driver" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/m"><BaseUnit kg="1" m="1" s="-1"/></Unit>
    <Unit name="N.m/m"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="s/m"><BaseUnit s="1" m="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Events: end of the drive cycle"/>
    <Category name="logStatusWarning" description="Warnings: clamped inputs"/>
    <Category name="logStatusError" description="Errors: illegal calls, bad values"/>
    <Category name="logAll" description="Everything, including debug detail"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1369" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="cycle" valueReference="1" description="Drive cycle: udds, hwfet or udds_city (the stabilised UDDS phase; shipped in resources/), or the path of a CSV file with the header time_s,speed_mps (relative paths from the working directory of the host)" causality="parameter" variability="fixed" initial="exact">
      <String start="udds"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="2" description="Vehicle mass M of eq. 8 (paper: 980 kg conventional, 1130 kg hybrid)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="1" max="100000" start="1130.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_radius" valueReference="3" description="Tyre effective radius r (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.05" max="2" start="0.2876"/>
    </ScalarVariable>
    <ScalarVariable name="rotating_inertia" valueReference="4" description="Rotating inertia seen at the wheels, eq. 8 term (I_e+I_t)(N_t N_d)^2 + I_d N_d^2 + I_w; default: wheels and tyres only, as in VehicleBody" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="10000" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="drag_area" valueReference="5" description="Drag area Cd*A (0.33 x 1.8 m2)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="0" max="50" start="0.594"/>
    </ScalarVariable>
    <ScalarVariable name="air_density" valueReference="6" description="Air density rho of eq. 2" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" min="0" max="2" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_f0" valueReference="7" description="Rolling resistance coefficient at rest (eq. 1: 0.01)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="0.1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_f1" valueReference="8" description="Speed dependence of rolling resistance f0 (1 + f1 v); 1/44.704 s/m is eq. 1 with V in km/h (see errata)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s/m" min="0" max="1" start="0.0223694"/>
    </ScalarVariable>
    <ScalarVariable name="gravity" valueReference="9" description="Gravitational acceleration" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s2" min="9.7" max="9.9" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="look_ahead_time" valueReference="10" description="Look-ahead time of the requested acceleration a_req = (v_cycle(t + look_ahead_time) - v) / look_ahead_time (eq. 5 with dt = look_ahead_time)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.01" max="10" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="kp" valueReference="11" description="Proportional gain of the PI on the speed error v_cycle(t) - v" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/m" min="0" max="100000" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="ki" valueReference="12" description="Integral gain of the PI on the speed error" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/m" min="0" max="100000" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="max_drive_torque" valueReference="13" description="Wheel torque that corresponds to accelerator = 1 (upper saturation of wheel_torque_demand)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="1" max="1000000" start="2000.0"/>
    </ScalarVariable>
    <ScalarVariable name="max_brake_torque" valueReference="14" description="Wheel braking torque that corresponds to brake = 1 (lower saturation of wheel_torque_demand is -max_brake_torque)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="1" max="1000000" start="3000.0"/>
    </ScalarVariable>
    <ScalarVariable name="sample_time" valueReference="15" description="Sample time of the discrete controller (also its internal step)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.0001" max="1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="vehicle_speed" valueReference="16" description="Measured vehicle speed" causality="input" variability="continuous">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="cycle_speed" valueReference="17" description="Cycle speed at the current time, linear between the cycle samples" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="accelerator" valueReference="18" description="Accelerator demand max(T,0)/max_drive_torque, 0..1" causality="output" variability="discrete" initial="calculated">
      <Real unit="1" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="brake" valueReference="19" description="Brake demand max(-T,0)/max_brake_torque, 0..1" causality="output" variability="discrete" initial="calculated">
      <Real unit="1" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_torque_demand" valueReference="20" description="Wheel torque demand T = feed-forward + PI, saturated to [-max_brake_torque, max_drive_torque] (negative = braking)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="requested_acceleration" valueReference="21" description="a_req of the feed-forward (eq. 5 over the look-ahead time)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="feedforward_torque" valueReference="22" description="Feed-forward part of the demand, eq. 8 at a_req" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="speed_error" valueReference="23" description="Speed error v_cycle(t) - v at the last sample" causality="output" variability="discrete" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="cycle_duration" valueReference="24" description="Time of the last sample of the cycle" causality="output" variability="discrete" initial="calculated">
      <Real unit="s"/>
    </ScalarVariable>
    <ScalarVariable name="cycle_distance" valueReference="25" description="Distance of the cycle (trapezoidal integral of its speed)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="17"/>
      <Unknown index="18"/>
      <Unknown index="19"/>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
