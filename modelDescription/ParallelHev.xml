<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ParallelHev" guid="@GUID@"
  description="Parallel hybrid car (Eckert et al.): 1.0 L SI engine, clutch and 5-speed gearbox on the front axle, DC motors at the rear (differential or in-wheel), Li-ion battery behind a boost converter, tyre traction limits with weight transfer"
  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="ParallelHev" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="A.h"><BaseUnit s="1" A="1" factor="3600"/></Unit>
    <Unit name="F"><BaseUnit kg="-1" m="-2" s="4" A="2"/></Unit>
    <Unit name="H"><BaseUnit kg="1" m="2" s="-2" A="-2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
    <Unit name="V.s/rad"><BaseUnit kg="1" m="2" s="-2" A="-1" rad="-1"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="kg/m3"><BaseUnit kg="1" m="-3"/></Unit>
    <Unit name="kg/s"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="m/s3"><BaseUnit m="1" s="-3"/></Unit>
    <Unit name="m2"><BaseUnit m="2"/></Unit>
    <Unit name="ml"><BaseUnit m="3" factor="1e-06"/></Unit>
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
  <DefaultExperiment startTime="0" stopTime="1369" stepSize="0.01"/>
  <VendorAnnotations>
    <Tool name="hevfmu">
      <Effects>
        <Effect name="aero_drag" flag="effect_aero_drag"
                parameters="drag_coefficient"
                signals="vehicle_speed acceleration fuel_rate"
                resembles="any resistance that grows with the square of the speed (a roof load, open windows); a steady headwind w gives 0.5 rho CdA (v + w)^2, the same plus parts linear in speed and constant, which the rolling coefficients take up"
                description="Aerodynamic drag 0.5 rho Cd A v|v| (paper eq. 2): grows with the square of the speed"/>
        <Effect name="rolling_speed_dependence" flag="effect_rolling_speed_dependence"
                parameters="rolling_f1"
                signals="vehicle_speed acceleration fuel_rate"
                resembles="any resistance linear in speed: a brake pad or bearing seal that drags harder the faster it turns, the cross term 2 w v of a steady headwind on top of the drag"
                description="Speed dependence of the rolling resistance f0 (1 + f1 |v|) (paper eq. 1)"/>
        <Effect name="road_grade" flag="effect_road_grade"
                parameters="grade_scale"
                signals="acceleration vehicle_speed potential_energy fuel_rate"
                resembles="forces tied to position rather than time: a grade table shifted in distance or from another route, a wind that changes along the route; a distance sensor that reads long or short moves every slope force along the route"
                description="Road grade from the grade-versus-distance table grade_table (scaled by grade_scale) added to the road_grade input"/>
        <Effect name="regen_limit" flag="effect_regen_limit"
                parameters="regen_fraction"
                signals="motor1_torque motor1_current battery_current battery_soc"
                resembles="anything that cuts recuperation at the same moments: a battery charge-current or voltage limit, a cold or full pack, brake blending that favours the friction brakes"
                description="Regenerative torque limited to regen_fraction of the motoring envelope (paper: 20 %); off, the motors regenerate up to their full envelope"/>
        <Effect name="battery_resistance" flag="effect_battery_resistance"
                parameters="battery_r0_cell battery_r1_cell battery_c1_cell"
                signals="battery_voltage battery_current battery_soc"
                resembles="a terminal voltage that drops with current for another reason: cable and contactor resistance, a cold pack, a weak cell; a lagging voltage sensor or its filter relaxes like the R1-C1 pair"
                description="Battery ohmic resistance R0 plus the R1-C1 polarisation pair: terminal voltage sags with current and relaxes with the RC time constant"/>
        <Effect name="motor_current_dynamics" flag="effect_motor_current_dynamics"
                parameters="motor_current_bandwidth"
                signals="motor1_current motor1_torque jerk"
                resembles="any first-order lag between the torque request and the motor current: a current sensor's filter, a delayed torque command on the bus, an inverter's rate limit"
                description="Armature current follows its reference through the PI current loop (first order, motor_current_bandwidth); off, the current and torque follow the request instantly"/>
        <Effect name="engine_lag" flag="effect_engine_lag"
                parameters="engine_lag_time_constant"
                signals="engine_torque engine_speed fuel_rate acceleration jerk"
                resembles="any delay between the throttle command and the engine torque: a throttle actuator's rate limit, a transport delay of the command, the filter of the engine-speed or fuel-rate sensor"
                description="Intake manifold filling: the engine's combustion torque follows the map through a first-order lag (0.1-0.3 s), so tip-ins and tip-outs build up over the time constant; off, the map torque acts at once"/>
        <Effect name="driveline_losses" flag="effect_driveline_losses"
                parameters="driveline_loss_constant driveline_loss_fraction"
                signals="acceleration vehicle_speed fuel_rate battery_current driveline_loss_torque"
                resembles="a drive that delivers less than the model at the same command: an engine map or a motor torque constant that overstates the torque, a lower gear efficiency (a fraction without a constant; coasting, where a loss adds drag, tells the constant apart); a dragging brake gives the constant alone"
                description="Torque-dependent mesh and bearing losses T_loss = c0 + c1 |T_drive| at the wheels, opposing the rotation: less drive under load, extra drag when coasting, on top of the driveline efficiency"/>
        <Effect name="rotating_inertia" flag="effect_rotating_inertia"
                parameters="extra_rotating_inertia" same_physics_as="wheels_inertia"
                signals="acceleration vehicle_speed engine_speed fuel_rate battery_current"
                resembles="on a level road, a heavier vehicle with a smaller rolling coefficient; larger engine or motor inertias, which also show in the engine speed at shifts"
                description="Rotating inertia at the wheels beyond the paper's Table 1 (brake discs, hubs, half-shafts): adds J/r^2 to the mass in every acceleration and deceleration and slows the clutch's lock-up after a shift. The plant uses only wheels_inertia + extra_rotating_inertia, so it is the same physics as a larger wheels_inertia"/>
        <Effect name="clutch_slip" flag="effect_clutch_slip"
                parameters="shift_disengage_time shift_synchronise_time shift_engage_time"
                signals="clutch_slip_speed clutch_phase clutch_torque engine_speed acceleration jerk vehicle_speed"
                resembles="anything that interrupts traction at shifts: a slower shift actuator, a controller that ramps the torque down and up around each shift, a shift schedule other than the model's"
                description="Shift dynamics of the dry clutch: capacity ramps down, the gearbox synchronises with the clutch open, the clutch slips while it re-engages: the traction interruption and the engine-speed flare of every shift; off, shifts are instantaneous and the clutch re-locks at once"/>
        <Effect name="engine_start_stop" flag="effect_engine_start_stop"
                parameters="starter_torque firing_speed start_fuel"
                signals="engine_speed fuel_rate fuel_used starter_shaft_torque clutch_phase acceleration"
                resembles="transients at engine starts and stops from elsewhere: the motors filling in torque during the start, a belt starter-generator instead of a pinion starter, warm-up enrichment"
                description="Engine start and stop transients: cranking by the starter up to the firing speed with the clutch open, start enrichment fuel after firing, stall below half the firing speed; the run-down after switch-off is friction-driven as in the nominal model"/>
        <Effect name="driveline_compliance" flag="effect_driveline_compliance"
                parameters="driveline_stiffness driveline_damping"
                signals="acceleration jerk engine_speed front_wheel_speed front_shaft_torque front_shaft_twist"
                resembles="any oscillation near the same frequency from elsewhere: engine-mount rock, clutch judder, the tyres' longitudinal compliance, a suspension fore-aft mode; gear backlash adds a dead band that a linear shaft lacks"
                description="Half-shaft torsional stiffness and damping between the front driveline and the front wheels: the shuffle oscillation after tip-ins, shifts and clutch lock-ups, behind the jerk"/>
        <Effect name="tyre_slip" flag="effect_tyre_slip"
                parameters="tyre_slip_stiffness tyre_slip_shape"
                signals="front_wheel_speed rear_wheel_speed engine_speed motor1_speed front_tyre_slip rear_tyre_slip battery_current fuel_rate"
                resembles="a wheel or machine speed that disagrees with the vehicle speed for another reason: a wheel-speed sensor's scale, a rolling radius set wrong or changing with wear, pressure or temperature (a ratio constant in speed, where slip grows with the force)"
                description="Longitudinal tyre slip on the rising branch of the curve F = road_friction W sin(C atan(B s)), quasi-static per rolling axle: the wheels, and the engine and motors geared to them, turn faster than the vehicle under drive and slower under braking, and the slip power F (w r - v) is lost; beyond the peak the axle slides at the friction limit as without the effect"/>
        <Presets>
          <Preset name="paper" effects="aero_drag rolling_speed_dependence regen_limit battery_resistance motor_current_dynamics clutch_slip"/>
          <Preset name="rigid_minimal" effects=""/>
          <Preset name="drivability" effects="aero_drag rolling_speed_dependence regen_limit battery_resistance motor_current_dynamics clutch_slip engine_lag engine_start_stop driveline_compliance"/>
          <Preset name="all" effects="aero_drag rolling_speed_dependence road_grade regen_limit battery_resistance motor_current_dynamics clutch_slip engine_lag engine_start_stop driveline_losses rotating_inertia driveline_compliance tyre_slip"/>
        </Presets>
      </Effects>
    </Tool>
  </VendorAnnotations>
  <ModelVariables>
    <ScalarVariable name="configuration" valueReference="1" description="Propulsion configuration: 0 conventional (engine only), 1 one rear motor through a differential, 2 two in-wheel rear motors" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="motor_variant" valueReference="2" description="Electric machine of the paper: 12 (12 kW, 200 N.m, 1500 rpm) or 5 (5 kW, 50 N.m, 4000 rpm)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="5" max="12" start="12"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="3" description="Vehicle mass (paper: 980 kg conventional, 1130 kg hybrid)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="100" max="5000" start="1130.0"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_radius" valueReference="4" description="Tyre effective radius (175/70R13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.1" max="1" start="0.2876"/>
    </ScalarVariable>
    <ScalarVariable name="drag_coefficient" valueReference="5" description="Aerodynamic drag coefficient Cd" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="2" start="0.33"/>
    </ScalarVariable>
    <ScalarVariable name="frontal_area" valueReference="6" description="Frontal area A" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="0.1" max="10" start="1.8"/>
    </ScalarVariable>
    <ScalarVariable name="air_density" valueReference="7" description="Air density" causality="parameter" variability="tunable" initial="exact">
      <Real unit="kg/m3" min="0" max="2" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_f0" valueReference="8" description="Rolling resistance coefficient at rest (paper eq. 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="0.1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_f1" valueReference="9" description="Speed dependence f = f0 (1 + f1 |v|); 1/44.704 s/m is Gillespie's (1 + V_mph/100) of eq. 1" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s/m" min="0" max="1" start="0.0223694"/>
    </ScalarVariable>
    <ScalarVariable name="wheelbase" valueReference="10" description="Wheelbase L" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="1" max="6" start="2.44"/>
    </ScalarVariable>
    <ScalarVariable name="cg_height" valueReference="11" description="Height of the centre of gravity h" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.1" max="3" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="cg_to_front_axle" valueReference="12" description="Longitudinal distance front axle to CG (b); must add up with cg_to_rear_axle to the wheelbase" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.1" max="5" start="0.98"/>
    </ScalarVariable>
    <ScalarVariable name="cg_to_rear_axle" valueReference="13" description="Longitudinal distance rear axle to CG (c)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.1" max="5" start="1.46"/>
    </ScalarVariable>
    <ScalarVariable name="road_friction" valueReference="14" description="Tyre-road peak friction coefficient mu (eqs. 14-15)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="0.05" max="1.5" start="0.9"/>
    </ScalarVariable>
    <ScalarVariable name="engine_inertia" valueReference="15" description="Engine inertia I_e (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.01" max="2" start="0.1367"/>
    </ScalarVariable>
    <ScalarVariable name="idle_speed" valueReference="16" description="Idle speed held by the idle governor (800 rpm)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="50" max="150" start="83.7758"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_density" valueReference="17" description="Gasoline density for eqs. 19-20" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" min="600" max="900" start="749.0"/>
    </ScalarVariable>
    <ScalarVariable name="gear_ratio_1" valueReference="18" description="Gearbox ratio, 1st gear" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.3" max="10" start="4.27"/>
    </ScalarVariable>
    <ScalarVariable name="gear_ratio_2" valueReference="19" description="Gearbox ratio, 2nd gear" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.3" max="10" start="2.35"/>
    </ScalarVariable>
    <ScalarVariable name="gear_ratio_3" valueReference="20" description="Gearbox ratio, 3rd gear" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.3" max="10" start="1.48"/>
    </ScalarVariable>
    <ScalarVariable name="gear_ratio_4" valueReference="21" description="Gearbox ratio, 4th gear" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.3" max="10" start="1.05"/>
    </ScalarVariable>
    <ScalarVariable name="gear_ratio_5" valueReference="22" description="Gearbox ratio, 5th gear" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.3" max="10" start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="gear_inertia_1" valueReference="23" description="Gearbox inertia in 1st gear, engine side (Table 1: 17e-4)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0017"/>
    </ScalarVariable>
    <ScalarVariable name="gear_inertia_2" valueReference="24" description="Gearbox inertia in 2nd gear, engine side" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0022"/>
    </ScalarVariable>
    <ScalarVariable name="gear_inertia_3" valueReference="25" description="Gearbox inertia in 3rd gear, engine side" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0029"/>
    </ScalarVariable>
    <ScalarVariable name="gear_inertia_4" valueReference="26" description="Gearbox inertia in 4th gear, engine side" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0039"/>
    </ScalarVariable>
    <ScalarVariable name="gear_inertia_5" valueReference="27" description="Gearbox inertia in 5th gear, engine side" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0054"/>
    </ScalarVariable>
    <ScalarVariable name="differential_ratio" valueReference="28" description="Differential ratio N_d (front, and rear in the differential configuration)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="10" start="4.87"/>
    </ScalarVariable>
    <ScalarVariable name="differential_inertia" valueReference="29" description="Differential inertia I_d (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.000922"/>
    </ScalarVariable>
    <ScalarVariable name="wheels_inertia" valueReference="30" description="Wheels and tyres inertia I_w, all four (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="20" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_efficiency" valueReference="31" description="Driveline efficiency eta_td (not given in the paper; 0.95 typical of a manual transaxle)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.5" max="1" start="0.95"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_friction_coefficient" valueReference="32" description="Clutch friction coefficient mu_cl (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.05" max="1" start="0.27"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_faces" valueReference="33" description="Number of friction faces n (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="20" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_outer_radius" valueReference="34" description="Clutch disc outer radius R_o (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.02" max="0.3" start="0.095"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_inner_radius" valueReference="35" description="Clutch disc inner radius R_i (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.01" max="0.3" start="0.0675"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_normal_force" valueReference="36" description="Clutch clamp force F_n (eq. 13)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N" min="100" max="50000" start="2500.0"/>
    </ScalarVariable>
    <ScalarVariable name="shift_disengage_time" valueReference="37" description="Gear shift phase 1: clutch disengagement" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.01" max="2" start="0.3"/>
    </ScalarVariable>
    <ScalarVariable name="shift_synchronise_time" valueReference="38" description="Gear shift phase 2: synchronisation" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.01" max="2" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="shift_engage_time" valueReference="39" description="Gear shift phase 3: re-engagement with rising capacity" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.01" max="2" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="motor_torque_constant" valueReference="40" description="DC machine torque constant K_T (eq. 21)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V.s/rad" min="0.01" max="10" start="1.98"/>
    </ScalarVariable>
    <ScalarVariable name="motor_armature_resistance" valueReference="41" description="Armature resistance r_a (eq. 22)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" min="0.001" max="10" start="0.082"/>
    </ScalarVariable>
    <ScalarVariable name="motor_armature_inductance" valueReference="42" description="Armature inductance L_a (eq. 22)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="H" min="1e-05" max="1" start="0.002"/>
    </ScalarVariable>
    <ScalarVariable name="regen_fraction" valueReference="43" description="Regenerative torque limit as a fraction of the maximum torque curve (paper: 20 %)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="battery_capacity" valueReference="44" description="Battery capacity (eq. 24)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A.h" min="0.1" max="500" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_cells_in_series" valueReference="45" description="Cells in series (NMC, 3.0-4.2 V each)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="400" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_r0_cell" valueReference="46" description="Ohmic resistance per cell" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" min="0" max="1" start="0.0015"/>
    </ScalarVariable>
    <ScalarVariable name="battery_r1_cell" valueReference="47" description="Polarisation resistance per cell (RC pair)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" min="0" max="1" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="battery_c1_cell" valueReference="48" description="Polarisation capacitance per cell (RC pair)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="F" min="1" max="10000000.0" start="20000.0"/>
    </ScalarVariable>
    <ScalarVariable name="dc_link_voltage" valueReference="49" description="DC-link voltage behind the boost converter (the motors' supply)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="V" min="12" max="1000" start="400.0"/>
    </ScalarVariable>
    <ScalarVariable name="converter_efficiency" valueReference="50" description="Boost converter efficiency" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.5" max="1" start="0.97"/>
    </ScalarVariable>
    <ScalarVariable name="brake_front_share" valueReference="51" description="Front share of the friction brake torque" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="initial_soc" valueReference="52" description="State of charge at the start (the paper starts full)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="internal_step" valueReference="53" description="Fixed internal integration step (at most 1 ms)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-05" max="0.001" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="throttle" valueReference="54" description="Accelerator command 0..1" causality="input" variability="continuous">
      <Real unit="1" min="0" max="1" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gear_request" valueReference="55" description="Requested gear 0 (neutral) .. 5" causality="input" variability="discrete">
      <Integer min="0" max="5" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="motor_torque_request" valueReference="56" description="Torque request per motor at its shaft (negative = regeneration)" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="brake_torque_request" valueReference="57" description="Friction brake torque request, all wheels together (magnitude)" causality="input" variability="continuous">
      <Real unit="N.m" min="0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="road_grade" valueReference="58" description="Road slope angle, positive uphill" causality="input" variability="continuous">
      <Real unit="rad" min="-0.5" max="0.5" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_on" valueReference="59" description="Engine running (false: no fuel, clutch open)" causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="vehicle_speed" valueReference="60" description="Vehicle speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="acceleration" valueReference="61" description="Vehicle acceleration" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="jerk" valueReference="62" description="Jerk (derivative of the acceleration)" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s3"/>
    </ScalarVariable>
    <ScalarVariable name="distance" valueReference="63" description="Distance travelled" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="engine_speed" valueReference="64" description="Engine speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque" valueReference="65" description="Engine brake torque" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_rate" valueReference="66" description="Fuel mass flow" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_used" valueReference="67" description="Fuel volume used since the start (eqs. 19-20)" causality="output" variability="continuous" initial="calculated">
      <Real unit="ml"/>
    </ScalarVariable>
    <ScalarVariable name="gear" valueReference="68" description="Gear engaged (0 = neutral or synchronising)" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="clutch_slip_speed" valueReference="69" description="Clutch slip speed, engine minus clutch disc" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_locked" valueReference="70" description="Clutch locked (no slip)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="clutch_phase" valueReference="71" description="Clutch phase: 0 engaged, 1 disengaging, 2 synchronising, 3 re-engaging, 4 launch, 5 open" causality="output" variability="discrete" initial="calculated">
      <Integer/>
    </ScalarVariable>
    <ScalarVariable name="clutch_capacity" valueReference="72" description="Present clutch torque capacity (eq. 13 times the engagement)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="clutch_torque" valueReference="73" description="Torque transmitted by the clutch" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="engine_wheel_torque" valueReference="74" description="Engine torque arriving at the front wheels" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="motor1_speed" valueReference="75" description="Motor 1 speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="motor1_torque" valueReference="76" description="Motor 1 shaft torque" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="motor1_current" valueReference="77" description="Motor 1 armature current" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="motor1_voltage" valueReference="78" description="Motor 1 armature voltage V_t" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="motor2_speed" valueReference="79" description="Motor 2 speed (in-wheel only, else 0)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="motor2_torque" valueReference="80" description="Motor 2 shaft torque" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="motor2_current" valueReference="81" description="Motor 2 armature current" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="motor2_voltage" valueReference="82" description="Motor 2 armature voltage V_t" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="battery_current" valueReference="83" description="Battery current (positive = discharge)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="battery_voltage" valueReference="84" description="Battery terminal voltage" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="battery_soc" valueReference="85" description="Battery state of charge (eq. 24)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="front_wheel_speed" valueReference="86" description="Front wheel speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="rear_wheel_speed" valueReference="87" description="Rear wheel speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="front_tractive_force" valueReference="88" description="Longitudinal tyre force, front axle" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="rear_tractive_force" valueReference="89" description="Longitudinal tyre force, rear axle" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="front_traction_limit" valueReference="90" description="Front traction limit mu W_f (eq. 14)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="rear_traction_limit" valueReference="91" description="Rear traction limit mu W_r (eq. 15)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="front_traction_limited" valueReference="92" description="Front axle at its traction limit" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="rear_traction_limited" valueReference="93" description="Rear axle at its traction limit" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="engine_shaft_work" valueReference="94" description="Engine shaft work since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_energy" valueReference="95" description="Fuel chemical energy (lower heating value) since the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="battery_chemical_energy" valueReference="96" description="Energy taken from the battery's open-circuit source" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="total_losses" valueReference="97" description="All losses since the start (driveline, clutch, motors, battery, brakes, tyres, rolling, aero)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="kinetic_energy" valueReference="98" description="Kinetic energy of the vehicle and its rotating parts" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="potential_energy" valueReference="99" description="Potential energy relative to the start" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="energy_residual" valueReference="100" description="Energy audit residual: sources - losses - stored (should stay near zero)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="effect_aero_drag" valueReference="101" description="Effect aero_drag: aerodynamic drag from drag_coefficient, frontal_area and air_density (off = no drag)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_rolling_speed_dependence" valueReference="102" description="Effect rolling_speed_dependence: rolling resistance grows with speed by rolling_f1 (off = rolling_f1 treated as 0)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_road_grade" valueReference="103" description="Effect road_grade: grade_scale times the grade_table profile at the distance travelled is added to the road_grade input (off = table ignored)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="effect_regen_limit" valueReference="104" description="Effect regen_limit: regenerative torque limited to regen_fraction of the envelope (off = full envelope)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_battery_resistance" valueReference="105" description="Effect battery_resistance: ohmic R0 and polarisation R1-C1 of the cells (off = R0 and R1 zero, terminal voltage = OCV)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_motor_current_dynamics" valueReference="106" description="Effect motor_current_dynamics: armature current through the PI loop of bandwidth motor_current_bandwidth (off = current follows the reference instantly)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="grade_table" valueReference="107" description="Road grade versus distance, distance_m:grade_rad pairs separated by commas, distances increasing; piecewise linear, constant beyond the ends (used with effect_road_grade)" causality="parameter" variability="fixed" initial="exact">
      <String start="0:0"/>
    </ScalarVariable>
    <ScalarVariable name="grade_scale" valueReference="108" description="Factor on the grade_table profile (the fit parameter of road_grade)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="-3" max="3" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="motor_current_bandwidth" valueReference="109" description="Bandwidth of the armature current loop (2 pi 50 Hz; the PI zero cancels the armature pole)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="10" max="5000" start="314.1592653589793"/>
    </ScalarVariable>
    <ScalarVariable name="effect_engine_lag" valueReference="110" description="Effect engine_lag: the combustion torque (above the motoring torque) follows the map through a first-order manifold-filling lag of engine_lag_time_constant, and the fuel follows the lagged torque (off = the map torque at once)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="engine_lag_time_constant" valueReference="111" description="Intake manifold filling time constant of the combustion torque (0.1-0.3 s for a port-injected SI engine)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.01" max="1" start="0.15"/>
    </ScalarVariable>
    <ScalarVariable name="effect_driveline_losses" valueReference="112" description="Effect driveline_losses: friction-like mesh and bearing loss torque driveline_loss_constant + driveline_loss_fraction |T_drive| at the wheels (constant split equally between the axles, fraction of each axle's drive torque), on top of the driveline efficiency (off = no extra losses)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_constant" valueReference="113" description="Load-independent loss torque at the wheels, both axles together (bearings, seals, oil churning)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="200" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_fraction" valueReference="114" description="Load-dependent loss torque as a fraction of each axle's drive torque magnitude at the wheels (gear mesh beyond the driveline efficiency)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="0.3" start="0.03"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_torque" valueReference="115" description="Driveline loss torque capacity at the wheels, both axles (effect driveline_losses; 0 without)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="effect_rotating_inertia" valueReference="116" description="Effect rotating_inertia: extra_rotating_inertia at the wheels, split equally between the axles, on top of the paper's Table 1 inertias (off = Table 1 only)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="extra_rotating_inertia" valueReference="117" description="Rotating inertia at the wheels beyond Table 1 (brake discs, hubs, half-shafts, CV joints), all four wheels together" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="20" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="effect_clutch_slip" valueReference="118" description="Effect clutch_slip: gear shifts run the clutch's disengage (shift_disengage_time), synchronise (shift_synchronise_time) and slipping re-engage (shift_engage_time) phases with the traction interruption (the paper's 1 s shift); off = idealised instantaneous shift, the clutch re-locks at once (launch from rest still slips)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_engine_start_stop" valueReference="119" description="Effect engine_start_stop: a switched-on engine below firing_speed does not fire; the starter cranks it with starter_torque (clutch open) until it fires, the start enrichment injects start_fuel over 1 s after firing, and an engine pulled below half the firing speed stalls (off = ideal starter: the engine fires at any speed, even at rest)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="starter_torque" valueReference="120" description="Starter torque at the crankshaft while cranking (0.8-1.2 kW starters give 15-40 N m)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="5" max="100" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="firing_speed" valueReference="121" description="Engine speed from which the engine fires (150-400 rpm; 250 rpm)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="10" max="100" start="26.18"/>
    </ScalarVariable>
    <ScalarVariable name="start_fuel" valueReference="122" description="Start enrichment: extra fuel mass per start, injected over 1 s after firing, producing no torque (warm restart 0.1-0.5 g)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="0" max="0.002" start="0.0003"/>
    </ScalarVariable>
    <ScalarVariable name="starter_shaft_torque" valueReference="123" description="Starter torque on the crankshaft (effect engine_start_stop; 0 without)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="starter_work" valueReference="124" description="Starter work on the crankshaft since the start, an energy source of the audit (effect engine_start_stop; 0 without)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="effect_driveline_compliance" valueReference="125" description="Effect driveline_compliance: the front driveline (differential, gearbox, and the engine with the clutch locked) drives the front wheels through half-shafts of driveline_stiffness and driveline_damping, a torsional degree of freedom integrated implicitly (off = rigid half-shafts)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_stiffness" valueReference="126" description="Torsional stiffness of both front half-shafts together at the wheels (5-50 kN m/rad per shaft pair for a small car); shuffle frequency about sqrt(k / J_driveline): 2.5 Hz in 1st, 13 Hz in 5th at 15 kN m/rad" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="1000" max="100000" start="15000.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_damping" valueReference="127" description="Torsional damping of the front half-shafts together (decay rate c / (2 J_driveline))" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" max="2000" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="front_shaft_torque" valueReference="128" description="Torque in the front half-shafts at the wheels (rigid: the driveline torque less what accelerates the driveline's own inertia)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="front_shaft_twist" valueReference="129" description="Front half-shaft twist, driveline minus wheel angle (effect driveline_compliance; 0 without)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="effect_tyre_slip" valueReference="130" description="Effect tyre_slip: each rolling axle transmits its tyre force at the steady slip of the curve road_friction W sin(tyre_slip_shape atan(tyre_slip_stiffness s)), s = (w r - v) / max(|v|, |w r|), so the wheels turn at v / (r (1 - s)) under drive and v (1 + s) / r under braking; the slip follows the force of the previous internal step (quasi-static; off = rolling without slip)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_slip_stiffness" valueReference="131" description="Slip curve stiffness factor B (the curve's initial slope is road_friction W B C per unit slip)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="50" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_slip_shape" valueReference="132" description="Slip curve shape factor C (about 1.65 for longitudinal force; the peak mu W is at s = tan(pi / (2 C)) / B)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1.1" max="2" start="1.65"/>
    </ScalarVariable>
    <ScalarVariable name="front_tyre_slip" valueReference="133" description="Longitudinal slip of the front tyres: rolling, the slip at which the curve gives the axle's force (effect tyre_slip; 0 without); sliding, (w r - v) / max(|v|, |w r|, 1 m/s)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="rear_tyre_slip" valueReference="134" description="Longitudinal slip of the rear tyres: rolling, the slip at which the curve gives the axle's force (effect tyre_slip; 0 without); sliding, (w r - v) / max(|v|, |w r|, 1 m/s)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
      <Unknown index="69"/>
      <Unknown index="70"/>
      <Unknown index="71"/>
      <Unknown index="72"/>
      <Unknown index="73"/>
      <Unknown index="74"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
      <Unknown index="77"/>
      <Unknown index="78"/>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
      <Unknown index="83"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="86"/>
      <Unknown index="87"/>
      <Unknown index="88"/>
      <Unknown index="89"/>
      <Unknown index="90"/>
      <Unknown index="91"/>
      <Unknown index="92"/>
      <Unknown index="93"/>
      <Unknown index="94"/>
      <Unknown index="95"/>
      <Unknown index="96"/>
      <Unknown index="97"/>
      <Unknown index="98"/>
      <Unknown index="99"/>
      <Unknown index="100"/>
      <Unknown index="115"/>
      <Unknown index="123"/>
      <Unknown index="124"/>
      <Unknown index="128"/>
      <Unknown index="129"/>
      <Unknown index="133"/>
      <Unknown index="134"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="60"/>
      <Unknown index="61"/>
      <Unknown index="62"/>
      <Unknown index="63"/>
      <Unknown index="64"/>
      <Unknown index="65"/>
      <Unknown index="66"/>
      <Unknown index="67"/>
      <Unknown index="68"/>
      <Unknown index="69"/>
      <Unknown index="70"/>
      <Unknown index="71"/>
      <Unknown index="72"/>
      <Unknown index="73"/>
      <Unknown index="74"/>
      <Unknown index="75"/>
      <Unknown index="76"/>
      <Unknown index="77"/>
      <Unknown index="78"/>
      <Unknown index="79"/>
      <Unknown index="80"/>
      <Unknown index="81"/>
      <Unknown index="82"/>
      <Unknown index="83"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="86"/>
      <Unknown index="87"/>
      <Unknown index="88"/>
      <Unknown index="89"/>
      <Unknown index="90"/>
      <Unknown index="91"/>
      <Unknown index="92"/>
      <Unknown index="93"/>
      <Unknown index="94"/>
      <Unknown index="95"/>
      <Unknown index="96"/>
      <Unknown index="97"/>
      <Unknown index="98"/>
      <Unknown index="99"/>
      <Unknown index="100"/>
      <Unknown index="115"/>
      <Unknown index="123"/>
      <Unknown index="124"/>
      <Unknown index="128"/>
      <Unknown index="129"/>
      <Unknown index="133"/>
      <Unknown index="134"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
