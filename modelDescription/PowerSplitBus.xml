<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="PowerSplitBus" guid="@GUID@"
  description="Power-split hybrid city bus (12 t): dual planetary (engine on PG1 carrier, MG1 on the sun, MG2 through PG2), full-time ANN diesel model, MG1/MG2 look-up tables, 600 V Li-ion pack, friction brakes, traction check; jerk by eq. 16 and numerically"
  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="PowerSplitBus" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="A"><BaseUnit A="1"/></Unit>
    <Unit name="A.h"><BaseUnit s="1" A="1" factor="3600"/></Unit>
    <Unit name="F"><BaseUnit kg="-1" m="-2" s="4" A="2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m/Pa"><BaseUnit m="3"/></Unit>
    <Unit name="Ohm"><BaseUnit kg="1" m="2" s="-3" A="-2"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="V"><BaseUnit kg="1" m="2" s="-3" A="-1"/></Unit>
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
    <Unit name="rad/s3"><BaseUnit rad="1" s="-3"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="s/m"><BaseUnit s="1" m="-1"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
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
                parameters="drag_coefficient"
                signals="vehicle_speed acceleration aero_drag_force mg2_torque"
                resembles="any resistance that grows with the square of the speed (a roof load, open windows); a steady headwind w gives 0.5 rho CdA (v + w)^2, the same plus parts linear in speed and constant, which the rolling coefficients take up"
                description="Aerodynamic drag 0.5 rho C_D A v^2 (paper eq. 12, tabulated): grows with the square of the speed"/>
        <Effect name="rolling_speed_dependence" flag="effect_rolling_speed_dependence"
                parameters="rolling_speed_coefficient"
                signals="vehicle_speed acceleration rolling_resistance_force"
                resembles="any resistance linear in speed: a brake pad or bearing seal that drags harder the faster it turns, the cross term 2 w v of a steady headwind on top of the drag"
                description="Speed dependence of the rolling-resistance coefficient f_r = C_h (0.0041 + c v) (paper eq. 11, Gillespie's truck-radial correlation): a resistance linear in speed on top of the constant part"/>
        <Effect name="rotating_inertia" flag="effect_rotating_inertia"
                parameters="tyre_inertia"
                signals="acceleration vehicle_speed jerk kinetic_energy"
                resembles="on a level road, a heavier bus (passengers) with a smaller rolling coefficient; larger machine or engine inertias, which also show in the MG1 and engine speeds"
                description="Rotating inertia of the four wheels with tyres (I_t in I'_o, eq. 16): adds 4 I_t / R_t^2 to the translating mass in every acceleration and deceleration"/>
        <Effect name="battery_resistance" flag="effect_battery_resistance"
                parameters="battery_r0_cell battery_r1_cell battery_c1_cell"
                signals="battery_voltage battery_current battery_soc battery_polarisation_voltage"
                resembles="a terminal voltage that drops with current for another reason: cable and contactor resistance, a cold pack, a weak cell; a lagging voltage sensor or its filter relaxes like the R1-C1 pair"
                description="Battery ohmic resistance R0 plus the R1-C1 polarisation pair: terminal voltage sags with current and relaxes with the RC time constant"/>
        <Effect name="road_grade" flag="effect_road_grade"
                parameters="grade_scale"
                signals="acceleration vehicle_speed grade_force potential_energy mg2_torque"
                resembles="forces tied to position rather than time: a grade table shifted in distance or from another route, a wind that changes along the route; a distance sensor that reads long or short moves every slope force along the route"
                description="Road grade from the grade-versus-distance table grade_table (scaled by grade_scale) added to the road_grade input: slope forces tied to position, not to time"/>
        <Effect name="regen_limit" flag="effect_regen_limit"
                parameters="regen_fraction"
                signals="mg2_torque battery_current battery_soc acceleration vehicle_speed"
                resembles="anything that cuts recuperation at the same moments: a battery charge-current or voltage limit, a cold or full pack, brake blending that favours the friction brakes"
                description="MG2's regenerative torque limited to regen_fraction of its generating envelope: less recuperation, the same brake pressure decelerates less"/>
        <Effect name="engine_lag" flag="effect_engine_lag"
                parameters="engine_torque_time_constant"
                signals="engine_torque engine_speed mg1_speed acceleration jerk u3"
                resembles="any delay between the fuel command and the engine torque: a fuel actuator's rate limit, a transport delay of the command, the filter of the engine-speed sensor"
                description="First-order lag of the engine torque behind the static ANN torque (combustion and turbocharger lag): torque builds up and decays with a time constant after every fuel change"/>
        <Effect name="driveline_losses" flag="effect_driveline_losses"
                parameters="driveline_loss_constant driveline_loss_fraction"
                signals="acceleration vehicle_speed driveline_loss_torque energy_residual"
                resembles="a drive that delivers less than the model at the same command: a machine torque constant or an engine model that overstates the torque, a lower gear efficiency (a fraction without a constant; coasting, where a loss adds drag, tells the constant apart); a dragging brake gives the constant alone"
                description="Torque-dependent mesh and bearing losses T_loss = c0 + c1 |T_drive| at the wheels, opposing the rotation: less drive under load, extra drag when coasting or regenerating"/>
        <Effect name="engine_start_stop" flag="effect_engine_start_stop"
                parameters="engine_compression_torque"
                signals="engine_torque engine_speed mg1_speed acceleration jerk"
                resembles="a ripple at engine starts and stops from elsewhere: MG1's torque ripple or cogging, an oscillating torque fill by the controller, engine-mount shake"
                description="Cranking and shut-down transients: the unfired engine's compression pulsation (two per revolution) on top of the mean ANN torque, felt through PG1 as a torque ripple on the ring while MG1 cranks the engine or it runs down"/>
        <Effect name="driveline_compliance" flag="effect_driveline_compliance"
                parameters="driveline_stiffness driveline_damping"
                signals="acceleration jerk jerk_numeric vehicle_speed wheel_speed driveline_twist driveline_shaft_torque"
                resembles="any oscillation near the same frequency from elsewhere: engine-mount rock, clutch judder, the tyres' longitudinal compliance, a suspension fore-aft mode; gear backlash adds a dead band that a linear shaft lacks"
                description="Half-shaft torsional stiffness and damping between the final drive and the wheels: every torque step excites the driveline's shuffle mode, the oscillation behind jerk"/>
        <Effect name="tyre_slip" flag="effect_tyre_slip"
                parameters="tyre_slip_stiffness tyre_slip_shape"
                signals="wheel_speed mg2_speed mg1_speed ring_speed engine_speed rear_tyre_slip battery_current"
                resembles="a wheel or machine speed that disagrees with the vehicle speed for another reason: a wheel-speed sensor's scale, a rolling radius set wrong or changing with wear, pressure or temperature (a ratio constant in speed, where slip grows with the force)"
                description="Longitudinal slip of the driven rear tyres on the slip curve mu W sin(C atan(B s)): the wheels, the ring and MG2 turn at v / (R_t (1 - s)) under drive and v (1 + s) / R_t under braking, so the machines run faster than the bus for the same speed and the slip dissipates power"/>
        <Presets>
          <Preset name="paper" effects="aero_drag rolling_speed_dependence rotating_inertia battery_resistance"/>
          <Preset name="rigid_minimal" effects=""/>
          <Preset name="all" effects="aero_drag rolling_speed_dependence rotating_inertia battery_resistance road_grade regen_limit engine_lag driveline_losses engine_start_stop driveline_compliance tyre_slip"/>
        </Presets>
      </Effects>
    </Tool>
  </VendorAnnotations>
  <ModelVariables>
    <ScalarVariable name="mass" valueReference="1" description="Gross vehicle mass m (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="1000" max="40000" start="12000.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_radius" valueReference="2" description="Wheel radius R_t (Table 1 prints m2; it is m)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.2" max="1.0" start="0.51"/>
    </ScalarVariable>
    <ScalarVariable name="drag_coefficient" valueReference="3" description="Aerodynamic drag coefficient C_D (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="2" start="0.4"/>
    </ScalarVariable>
    <ScalarVariable name="frontal_area" valueReference="4" description="Frontal area A (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m2" min="0.5" max="20" start="9.0"/>
    </ScalarVariable>
    <ScalarVariable name="air_density" valueReference="5" description="Air density (not in the paper; 20 C)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/m3" min="0" max="2" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_coefficient_scale" valueReference="6" description="C_h of the rolling-resistance table f_r = C_h (0.0041 + 0.000041 V_mph) (Gillespie, truck radials)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="5" start="1.2"/>
    </ScalarVariable>
    <ScalarVariable name="final_drive_ratio" valueReference="7" description="Final drive ratio i0 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="20" start="4.88"/>
    </ScalarVariable>
    <ScalarVariable name="k1" valueReference="8" description="PG1 ring/sun teeth ratio k1 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1.2" max="5" start="2.63"/>
    </ScalarVariable>
    <ScalarVariable name="k2" valueReference="9" description="PG2 ring/sun teeth ratio k2 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1.2" max="5" start="2.11"/>
    </ScalarVariable>
    <ScalarVariable name="engine_inertia" valueReference="10" description="Engine inertia I_e (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.01" max="20" start="1.35"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_inertia" valueReference="11" description="MG1 rotor inertia I_g (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.001" max="10" start="0.33"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_inertia" valueReference="12" description="MG2 rotor inertia I_m (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0.001" max="10" start="0.33"/>
    </ScalarVariable>
    <ScalarVariable name="ring1_inertia" valueReference="13" description="PG1 ring inertia I_r1 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0015"/>
    </ScalarVariable>
    <ScalarVariable name="sun1_inertia" valueReference="14" description="PG1 sun inertia I_s1 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0015"/>
    </ScalarVariable>
    <ScalarVariable name="carrier1_inertia" valueReference="15" description="PG1 carrier inertia I_c1 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0015"/>
    </ScalarVariable>
    <ScalarVariable name="sun2_inertia" valueReference="16" description="PG2 sun inertia I_s2 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0015"/>
    </ScalarVariable>
    <ScalarVariable name="carrier2_inertia" valueReference="17" description="PG2 carrier inertia I_c2 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="1" start="0.0015"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_inertia" valueReference="18" description="Inertia of one wheel with tyre I_t (not in the paper: 275/70 R22.5 on a steel rim)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg.m2" min="0" max="100" start="15.0"/>
    </ScalarVariable>
    <ScalarVariable name="carrier_hold_capacity" valueReference="19" description="Static friction of the stopped engine holding the carrier in EV mode" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="5000" start="250.0"/>
    </ScalarVariable>
    <ScalarVariable name="brake_gain" valueReference="20" description="Wheel brake torque (all wheels) per brake cylinder pressure: 8 bar gives 48 kN.m, 0.8 g on 12 t" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/Pa" min="0.0001" max="1" start="0.06"/>
    </ScalarVariable>
    <ScalarVariable name="brake_front_share" valueReference="21" description="Front-axle share of the friction brake force (traction check)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="road_friction" valueReference="22" description="Tyre-road friction coefficient mu of the traction check" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.05" max="1.5" start="0.8"/>
    </ScalarVariable>
    <ScalarVariable name="max_fuel_rate" valueReference="23" description="Upper clamp of fuel_rate_command (205 kW x 200 g/kWh = 0.0114 kg/s)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg/s" min="0.001" max="0.05" start="0.012"/>
    </ScalarVariable>
    <ScalarVariable name="min_injection_speed" valueReference="24" description="The ECU injects no fuel below this engine speed (firing limit 35 rad/s + 8 rad/s)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" max="100" start="43.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_capacity" valueReference="25" description="Battery capacity (bus pack, 24 kWh)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A.h" min="1" max="1000" start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_cells_in_series" valueReference="26" description="NMC cells in series (600 V nominal at 3.70 V per cell)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="400" start="162.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_r0_cell" valueReference="27" description="Ohmic resistance per cell" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" min="1e-06" max="1" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="battery_r1_cell" valueReference="28" description="Polarisation resistance per cell (RC pair)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Ohm" min="1e-06" max="1" start="0.0005"/>
    </ScalarVariable>
    <ScalarVariable name="battery_c1_cell" valueReference="29" description="Polarisation capacitance per cell (RC pair)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="F" min="1" max="10000000.0" start="40000.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_max_discharge_current" valueReference="30" description="Discharge current limit" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" min="1" max="5000" start="400.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_max_charge_current" valueReference="31" description="Charge current limit" causality="parameter" variability="fixed" initial="exact">
      <Real unit="A" min="1" max="5000" start="300.0"/>
    </ScalarVariable>
    <ScalarVariable name="converter_efficiency" valueReference="32" description="DC/DC converter efficiency between pack and MG inverters" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.5" max="1" start="0.98"/>
    </ScalarVariable>
    <ScalarVariable name="initial_soc" valueReference="33" description="State of charge at the start" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.6"/>
    </ScalarVariable>
    <ScalarVariable name="initial_engine_speed" valueReference="34" description="Engine speed at the start" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" max="250" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="initial_vehicle_speed" valueReference="35" description="Vehicle speed at the start" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="-5" max="30" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="internal_step" valueReference="36" description="Fixed internal integration step (at most 1 ms)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="1e-05" max="0.001" start="0.001"/>
    </ScalarVariable>
    <ScalarVariable name="engine_ann_file" valueReference="37" description="Engine ANN JSON (schema hevfmu.engine_ann/1); empty: the shipped resources/engine_ann.json" causality="parameter" variability="fixed" initial="exact">
      <String start=""/>
    </ScalarVariable>
    <ScalarVariable name="fuel_rate_command" valueReference="38" description="Fuel mass flow command to the injectors" causality="input" variability="continuous">
      <Real unit="kg/s" min="0" max="0.05" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_load" valueReference="39" description="MG1 load signal -1..1 (motor convention: positive drives the sun forwards)" causality="input" variability="continuous">
      <Real unit="1" min="-1" max="1" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_load" valueReference="40" description="MG2 load signal -1..1 (positive drives the bus forwards)" causality="input" variability="continuous">
      <Real unit="1" min="-1" max="1" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="brake_pressure" valueReference="41" description="Brake cylinder pressure" causality="input" variability="continuous">
      <Real unit="Pa" min="0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="road_grade" valueReference="42" description="Road slope angle, positive uphill" causality="input" variability="continuous">
      <Real unit="rad" min="-0.3" max="0.3" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_speed" valueReference="43" description="Engine speed = PG1 carrier speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_speed" valueReference="44" description="MG1 speed = PG1 sun speed, eq. 6" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_speed" valueReference="45" description="MG2 speed = (1 + k2) ring speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="ring_speed" valueReference="46" description="PG1 ring speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque" valueReference="47" description="Engine brake torque delivered to the carrier: the ANN torque (through the lag with effect_engine_lag, plus the compression pulsation with effect_engine_start_stop)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_torque" valueReference="48" description="MG1 torque (motor convention; negative while generating at positive speed)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_torque" valueReference="49" description="MG2 torque (motor convention)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="vehicle_speed" valueReference="50" description="Vehicle speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="acceleration" valueReference="51" description="Vehicle acceleration" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="jerk" valueReference="52" description="Vehicle jerk from eq. 16 (ERRATA form) with finite-difference torque rates (with effect_driveline_compliance from the wheel equation), mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s3"/>
    </ScalarVariable>
    <ScalarVariable name="jerk_numeric" valueReference="53" description="Vehicle jerk by differencing the acceleration over the internal steps, mean over the last communication step" causality="output" variability="continuous" initial="calculated">
      <Real unit="m/s3"/>
    </ScalarVariable>
    <ScalarVariable name="distance" valueReference="54" description="Distance travelled" causality="output" variability="continuous" initial="calculated">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="u1" valueReference="55" description="U1, eq. 17: MG1 contribution to the right side of eq. 16 (mean over the communication step)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s3"/>
    </ScalarVariable>
    <ScalarVariable name="u2" valueReference="56" description="U2, eq. 18: MG2 contribution to the right side of eq. 16 (mean over the communication step)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s3"/>
    </ScalarVariable>
    <ScalarVariable name="u3" valueReference="57" description="U3, eq. 19: engine contribution to the right side of eq. 16 (mean over the communication step)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s3"/>
    </ScalarVariable>
    <ScalarVariable name="battery_current" valueReference="58" description="Battery current (positive discharges)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <ScalarVariable name="battery_voltage" valueReference="59" description="Battery terminal voltage" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="battery_soc" valueReference="60" description="Battery state of charge" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_rate" valueReference="61" description="Fuel mass flow delivered" causality="output" variability="continuous" initial="calculated">
      <Real unit="kg/s"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_used" valueReference="62" description="Fuel volume used since the start (850 kg/m3)" causality="output" variability="continuous" initial="calculated">
      <Real unit="ml"/>
    </ScalarVariable>
    <ScalarVariable name="brake_torque" valueReference="63" description="Friction brake torque capacity at the wheels (gain x pressure)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="carrier_held" valueReference="64" description="EV mode: the stopped engine holds the carrier" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="traction_limited" valueReference="65" description="An axle's tyre force exceeds mu times its load (check only)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="battery_limited" valueReference="66" description="The pack could not deliver the machines' power" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="fuel_energy" valueReference="67" description="Fuel energy used (43 MJ/kg)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="engine_work" valueReference="68" description="Engine shaft work" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="battery_chemical_energy" valueReference="69" description="Chemical energy drawn from the battery" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="brake_energy" valueReference="70" description="Energy dissipated by the friction brakes" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="kinetic_energy" valueReference="71" description="Kinetic energy of bus and drivetrain (with effect_driveline_compliance plus the half-shafts' spring energy)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="energy_residual" valueReference="72" description="Mechanical ledger residual: source work - (kinetic + potential change + dissipation in road load, brakes, driveline losses and shaft damping)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="effect_aero_drag" valueReference="73" description="Effect aero_drag: aerodynamic drag table 0.5 rho C_D A v^2 from drag_coefficient, frontal_area and air_density (off = no drag)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="aero_drag_force" valueReference="74" description="Aerodynamic drag force at the present speed, positive against forward motion; 0 without effect_aero_drag" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="effect_rolling_speed_dependence" valueReference="75" description="Effect rolling_speed_dependence: the rolling-resistance coefficient grows with speed, f_r = C_h (0.0041 + rolling_speed_coefficient v) (off = rolling_speed_coefficient treated as 0)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_speed_coefficient" valueReference="76" description="Speed term of the rolling-resistance coefficient f_r = C_h (0.0041 + c v): Gillespie's 0.000041 per mph for truck radials is 9.1714e-5 s/m" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s/m" min="0" max="0.001" start="9.17143879742305e-05"/>
    </ScalarVariable>
    <ScalarVariable name="rolling_resistance_force" valueReference="77" description="Rolling-resistance force m g f_r(v) at the present speed, positive against forward motion" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="effect_rotating_inertia" valueReference="78" description="Effect rotating_inertia: the wheels' inertia (tyre_inertia per wheel, 4 wheels) adds to the output inertia I'_o (off = tyre_inertia treated as 0)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="effect_battery_resistance" valueReference="79" description="Effect battery_resistance: ohmic R0 and polarisation R1-C1 of the cells (off = R0 and R1 zero, terminal voltage = OCV)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="battery_polarisation_voltage" valueReference="80" description="Voltage across the pack's R1-C1 polarisation pair (positive while discharging); 0 without effect_battery_resistance" causality="output" variability="continuous" initial="calculated">
      <Real unit="V"/>
    </ScalarVariable>
    <ScalarVariable name="effect_road_grade" valueReference="81" description="Effect road_grade: grade_scale times the grade_table profile at the distance travelled is added to the road_grade input (off = table ignored)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="grade_table" valueReference="82" description="Road grade versus distance, distance_m:grade_rad pairs separated by commas, distances increasing; piecewise linear, constant beyond the ends (used with effect_road_grade)" causality="parameter" variability="fixed" initial="exact">
      <String start="0:0"/>
    </ScalarVariable>
    <ScalarVariable name="grade_scale" valueReference="83" description="Factor on the grade_table profile (the fit parameter of road_grade)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="-3" max="3" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="grade_force" valueReference="84" description="Slope force m g sin(theta) at the wheels, theta = road_grade input + profile, clamped to +-0.3 rad; positive uphill" causality="output" variability="continuous" initial="calculated">
      <Real unit="N"/>
    </ScalarVariable>
    <ScalarVariable name="potential_energy" valueReference="85" description="Potential energy relative to the start (m g times the height gained)" causality="output" variability="continuous" initial="calculated">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="effect_regen_limit" valueReference="86" description="Effect regen_limit: MG2's regenerative torque limited to regen_fraction of its generating envelope (off = full envelope)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="regen_fraction" valueReference="87" description="Share of MG2's generating envelope available for regenerative braking (the pack's charge acceptance, the ABS/ESC blending of a bus); used with effect_regen_limit" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="effect_engine_lag" valueReference="88" description="Effect engine_lag: the engine torque follows the ANN's static torque through a first-order lag of engine_torque_time_constant (off = instantly)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque_time_constant" valueReference="89" description="Time constant of the engine torque's first-order lag behind the ANN torque (combustion and turbocharger lag of the diesel); used with effect_engine_lag" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.005" max="3" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque_static" valueReference="90" description="ANN torque at the present engine speed and delivered fuel rate: what engine_torque follows with effect_engine_lag, equal to it without" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="effect_driveline_losses" valueReference="91" description="Effect driveline_losses: friction-like loss torque driveline_loss_constant + driveline_loss_fraction |T_drive| at the wheels, T_drive = i0 ((1 + k2) T_m - k1 T_g) (off = lossless gears)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_constant" valueReference="92" description="Load-independent driveline loss torque at the wheels (bearings, oil churning of PG1, PG2 and the final drive)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="2000" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_fraction" valueReference="93" description="Load-dependent driveline loss as a fraction of the drive torque magnitude at the wheels (gear mesh)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="0.3" start="0.03"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_loss_torque" valueReference="94" description="Driveline loss torque magnitude at the wheels; 0 without effect_driveline_losses" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="effect_engine_start_stop" valueReference="95" description="Effect engine_start_stop: while the engine turns unfired (cranking, shut-down, fuel cut) its cylinders' compression and expansion add -engine_compression_torque sin(2 theta) to the mean ANN torque, theta the crank angle (off = mean torque only)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="engine_compression_torque" valueReference="96" description="Amplitude of the unfired engine's gas torque pulsation, two compressions per revolution (4-cylinder four-stroke); used with effect_engine_start_stop" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="1500" start="300.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_crank_angle" valueReference="97" description="Crank angle of the engine modulo pi (the period of the compression pulsation); 0 without effect_engine_start_stop" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="effect_driveline_compliance" valueReference="98" description="Effect driveline_compliance: the final drive drives the wheels through half-shafts of driveline_stiffness and driveline_damping, a third degree of freedom (wheel speed) and the twist (off = rigid, the paper's model)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_stiffness" valueReference="99" description="Torsional stiffness of the half-shafts, both driven wheels together, at the wheels (1e5 N.m/rad: a 5.4 Hz shuffle mode against the ring side's ~90 kg.m2 at the wheels)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="10000" max="2000000" start="100000.0"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_damping" valueReference="100" description="Torsional damping of the half-shafts at the wheels (500 N.m.s/rad: damping ratio about 0.08)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" max="20000" start="500.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_speed" valueReference="101" description="Wheel angular speed (ring_speed / i0 without compliance)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_twist" valueReference="102" description="Half-shaft twist, final-drive side minus wheel angle; 0 without compliance" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="driveline_shaft_torque" valueReference="103" description="Torque the half-shafts carry at the wheels (rigid: what accelerates the wheel side and overcomes the road load)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="effect_tyre_slip" valueReference="104" description="Effect tyre_slip: the driven rear tyres transmit the rear axle force at the steady slip of the curve road_friction W_r sin(tyre_slip_shape atan(tyre_slip_stiffness s)), s = (w R_t - v) / max(|v|, |w R_t|), so the wheels, the ring and MG2 turn at v / (R_t (1 - s)) under drive and v (1 + s) / R_t under braking; the slip follows the force of the previous internal step (quasi-static) and stays at the curve's peak beyond it, with traction_limited set (off = rolling without slip)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_slip_stiffness" valueReference="105" description="Slip curve stiffness factor B (the curve's initial slope is road_friction W_r B C per unit slip)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1" max="50" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="tyre_slip_shape" valueReference="106" description="Slip curve shape factor C (about 1.65 for longitudinal force; the peak mu W_r is at s = tan(pi / (2 C)) / B)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="1.1" max="2" start="1.65"/>
    </ScalarVariable>
    <ScalarVariable name="rear_tyre_slip" valueReference="107" description="Longitudinal slip of the driven rear tyres, signed like their force (effect tyre_slip; 0 without)" causality="output" variability="continuous" initial="calculated">
      <Real unit="1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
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
      <Unknown index="74"/>
      <Unknown index="77"/>
      <Unknown index="80"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="90"/>
      <Unknown index="94"/>
      <Unknown index="97"/>
      <Unknown index="101"/>
      <Unknown index="102"/>
      <Unknown index="103"/>
      <Unknown index="107"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="43"/>
      <Unknown index="44"/>
      <Unknown index="45"/>
      <Unknown index="46"/>
      <Unknown index="47"/>
      <Unknown index="48"/>
      <Unknown index="49"/>
      <Unknown index="50"/>
      <Unknown index="51"/>
      <Unknown index="52"/>
      <Unknown index="53"/>
      <Unknown index="54"/>
      <Unknown index="55"/>
      <Unknown index="56"/>
      <Unknown index="57"/>
      <Unknown index="58"/>
      <Unknown index="59"/>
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
      <Unknown index="74"/>
      <Unknown index="77"/>
      <Unknown index="80"/>
      <Unknown index="84"/>
      <Unknown index="85"/>
      <Unknown index="90"/>
      <Unknown index="94"/>
      <Unknown index="97"/>
      <Unknown index="101"/>
      <Unknown index="102"/>
      <Unknown index="103"/>
      <Unknown index="107"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
