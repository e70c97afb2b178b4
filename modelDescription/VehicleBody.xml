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
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="m/s3"><BaseUnit m="1" s="-3"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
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
  <VendorAnnotations>
    <Tool name="hevfmu">
      <Effects>
        <Effect name="aero_drag" flag="effect_aero_drag"
                parameters="drag_area"
                signals="speed acceleration aero_drag_force"
                resembles="any resistance that grows with the square of the speed (a roof load, open windows); a steady headwind w gives 0.5 rho CdA (v + w)^2, the same plus parts linear in speed and constant, which the rolling coefficients take up"
                description="Aerodynamic drag 0.5 rho CdA v|v|: grows with the square of the speed, dominates coast-down at high speed"/>
        <Effect name="rolling_speed_dependence" flag="effect_rolling_speed_dependence"
                parameters="rolling_f1"
                signals="speed acceleration rolling_resistance_force"
                resembles="any resistance linear in speed: a brake pad or bearing seal that drags harder the faster it turns, the cross term 2 w v of a steady headwind on top of the drag"
                description="Speed dependence of the rolling resistance f0 (1 + f1 |v|): a resistance linear in speed on top of the constant f0 part"/>
        <Effect name="rotating_inertia" flag="effect_rotating_inertia"
                parameters="rotating_inertia"
                signals="acceleration speed jerk"
                resembles="on a level road, a heavier vehicle with a smaller rolling coefficient (only slope forces, which scale with the mass, tell them apart); any other inertia that turns with the wheels, such as heavier wheels and tyres or a trailer's wheels"
                description="Rotating inertia of wheels and driveline reflected to the wheels: adds J/r^2 to the mass in every acceleration and deceleration"/>
        <Effect name="road_grade" flag="effect_road_grade"
                parameters="grade_scale"
                signals="acceleration speed grade_force potential_energy"
                resembles="forces tied to position rather than time: a grade table shifted in distance or from another route, a wind that changes along the route; a distance sensor that reads long or short moves every slope force along the route"
                description="Road grade from the grade-versus-distance table grade_table (scaled by grade_scale) added to the road_grade input: slope forces tied to position, not to time"/>
        <Effect name="driveline_losses" flag="effect_driveline_losses"
                parameters="driveline_loss_constant driveline_loss_fraction"
                signals="acceleration speed driveline_loss_torque"
                resembles="a drive-torque signal that reads high: a torque sensor's scale error k gives the fraction 1 - 1/k without a constant, and only negative drive torque, where a loss adds drag and a scale error takes it away, tells them apart; a dragging brake gives the constant alone, like the rolling coefficient f0"
                description="Torque-dependent mesh and bearing losses T_loss = c0 + c1 |T_drive| at the wheels, opposing the rotation: less drive under load, extra drag when coasting"/>
        <Effect name="driveline_compliance" flag="effect_driveline_compliance"
                parameters="driveline_stiffness driveline_damping"
                signals="acceleration jerk speed driveline_twist"
                resembles="any oscillation near the same frequency from elsewhere: engine-mount rock, clutch judder, the tyres' longitudinal compliance, a suspension fore-aft mode; gear backlash adds a dead band that a linear shaft lacks"
                description="Half-shaft torsional stiffness and damping between the driveline and the wheels: the oscillation behind jerk"/>
        <Effect name="tyre_slip" flag="effect_tyre_slip"
                parameters="tyre_slip_stiffness tyre_slip_shape road_friction"
                signals="wheel_speed wheel_slip acceleration speed"
                resembles="a wheel or machine speed that disagrees with the vehicle speed for another reason: a wheel-speed sensor's scale, a rolling radius set wrong or changing with wear, pressure or temperature (a ratio constant in speed, where slip grows with the force)"
                description="Longitudinal tyre slip curve F = mu W sin(C atan(B s)) with a wheel-speed degree of freedom: wheel speed runs ahead of the vehicle under drive, behind it under braking, and the force saturates at mu W"/>
        <Presets>
          <Preset name="paper" effects="aero_drag rolling_speed_dependence rotating_inertia"/>
          <Preset name="rigid_minimal" effects=""/>
          <Preset name="all" effects="aero_drag rolling_speed_dependence rotating_inertia road_grade driveline_losses driveline_compliance tyre_slip"/>
        </Presets>
      </Effects>
    </Tool>
  </VendorAnnotations>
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
    <ScalarVariable name="acceleration" valueReference="16" description="Vehicle acceleration: the mean dv/dt over the last communication step (as an averaging accelerometer reports; it moves continuously with the instant the vehicle comes to rest), the instantaneous value before the first step" causality="output" variability="continuous" initial="calculated">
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
    <ScalarVariable name="effect_aero_drag" valueReference="29" description="Effect aero_drag: aerodynamic drag from drag_area and air_density (off = no drag)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_rolling_speed_dependence" valueReference="30" description="Effect rolling_speed_dependence: rolling resistance grows with speed by rolling_f1 (off = rolling_f1 treated as 0)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_rotating_inertia" valueReference="31" description="Effect rotating_inertia: rotating_inertia adds to the translating mass (off = treated as 0)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_road_grade" valueReference="32" description="Effect road_grade: grade_scale times the grade_table profile at the distance travelled is added to the road_grade input (off = table ignored)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="effect_driveline_losses" valueReference="33" description="Effect driveline_losses: friction-like loss torque driveline_loss_constant + driveline_loss_fraction |drive_torque| at the wheels (off = lossless)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="effect_driveline_compliance" valueReference="34" description="Effect driveline_compliance: drive torque acts on driveline_inertia coupled to the wheels through driveline_stiffness and driveline_damping (off = rigid)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="effect_tyre_slip" valueReference="35" description="Effect tyre_slip: wheel-speed degree of freedom and the slip curve F = road_friction W sin(tyre_slip_shape atan(tyre_slip_stiffness s)) (off = rolling without slip); needs effect_rotating_inertia" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="grade_table" valueReference="36" description="Road grade versus distance, distance_m:grade_rad pairs separated by commas, distances increasing; piecewise linear, constant beyond the ends (used with effect_road_grade)" causality="parameter" variability="fixed" initial="exact">
      <String start="0:0"/>
    </ScalarVariable>
    <ScalarVariable name="grade_scale" valueReference="37" description="Factor on the grade_table profile (the fit parameter of road_grade)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="-3" max="3" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_constant" valueReference="38" description="Load-independent driveline loss torque at the wheels (bearings, churning)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="200" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_fraction" valueReference="39" description="Load-dependent driveline loss as a fraction of the drive torque magnitude (gear mesh)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="0.3" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_inertia" valueReference="40" description="Driveline inertia on the input side of the half-shafts, referred to the wheels (engine, gearbox, motor reflected through the ratios)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.1" max="100" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_stiffness" valueReference="41" description="Torsional stiffness of the half-shafts, all driven wheels together, at the wheels" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="100" max="200000" start="5000.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_damping" valueReference="42" description="Torsional damping of the half-shafts, all driven wheels together" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" max="2000" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_slip_stiffness" valueReference="43" description="Slip curve stiffness factor B" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="50" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_slip_shape" valueReference="44" description="Slip curve shape factor C (1 to 2; about 1.65 for longitudinal force)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="2" start="1.65"/>
    </ScalarVariable>
    <ScalarVariable name="road_friction" valueReference="45" description="Tyre-road peak friction coefficient mu of the slip curve" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.05" max="1.5" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_speed" valueReference="46" description="Wheel angular speed (speed / wheel_radius without tyre slip)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_slip" valueReference="47" description="Longitudinal slip (wheel_speed r - speed) / max(|speed|, |wheel_speed r|, 1 m/s); 0 without tyre slip" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_twist" valueReference="48" description="Half-shaft twist, driveline minus wheel angle; 0 without compliance" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_shaft_torque" valueReference="49" description="Torque in the half-shafts at the wheels (the drive torque without compliance)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_torque" valueReference="50" description="Driveline loss torque magnitude at the wheels; 0 without driveline losses" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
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
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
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
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
