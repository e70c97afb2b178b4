<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="PowerSplitController" guid="@GUID@"
  description="Rule-based controller of the dual-planetary power-split hybrid bus (EV launch, MG1-cranked engine start, EVT-S, EVT-E, regenerative braking, engine stop) with the optional power-source torque changing rate limitation (TCRL) anti-jerk strategy"
  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="PowerSplitController" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N.m/Pa"><BaseUnit m="3"/></Unit>
    <Unit name="N.m/rad"><BaseUnit kg="1" m="2" s="-2" rad="-1"/></Unit>
    <Unit name="N.m/s"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="Pa"><BaseUnit kg="1" m="-1" s="-2"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="kg/s"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s3"><BaseUnit m="1" s="-3"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Events: mode changes, TCRL activation and release"/>
    <Category name="logStatusWarning" description="Warnings: clamped inputs"/>
    <Category name="logStatusError" description="Errors: illegal calls, bad values"/>
    <Category name="logAll" description="Everything, including debug detail"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1369" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="sample_time" valueReference="1" description="Controller sample period: inputs are sampled and outputs updated at t0 + k sample_time and held in between" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.0001" max="1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="2" description="Gross vehicle mass m (Table 1), for I'_o of eq. 16" causality="parameter" variability="fixed" initial="exact">
      <Real unit="kg" min="100" max="100000" start="12000.0"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_radius" valueReference="3" description="Wheel radius R_t (Table 1; printed there as m2, see ERRATA)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.05" max="2" start="0.51"/>
    </ScalarVariable>
    <ScalarVariable name="final_drive_ratio" valueReference="4" description="Final drive ratio i_0 (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.1" max="50" start="4.88"/>
    </ScalarVariable>
    <ScalarVariable name="k1" valueReference="5" description="PG1 ring/sun teeth ratio (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.1" max="10" start="2.63"/>
    </ScalarVariable>
    <ScalarVariable name="k2" valueReference="6" description="PG2 ring/sun teeth ratio (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.1" max="10" start="2.11"/>
    </ScalarVariable>
    <ScalarVariable name="brake_gain" valueReference="7" description="Mechanical brake torque at the wheels per brake cylinder pressure; must equal the plant's brake gain (0.05 N.m/Pa: 40 kN.m at 8 bar)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/Pa" min="1e-06" max="10" start="0.05"/>
    </ScalarVariable>
    <ScalarVariable name="hold_brake_torque" valueReference="8" description="Minimum mechanical brake torque at the wheels while the bus stands without a drive demand (holds it on a grade)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="3000.0"/>
    </ScalarVariable>
    <ScalarVariable name="soc_engine_on" valueReference="9" description="At or below this SoC the engine is started on any drive demand" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.4"/>
    </ScalarVariable>
    <ScalarVariable name="soc_engine_off" valueReference="10" description="The engine may be stopped on a low drive demand only at or above this SoC (hysteresis above soc_engine_on)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.45"/>
    </ScalarVariable>
    <ScalarVariable name="soc_regen_max" valueReference="11" description="At or above this SoC MG2 does not regenerate: the mechanical brakes take the whole braking demand" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.95"/>
    </ScalarVariable>
    <ScalarVariable name="ev_max_wheel_torque" valueReference="12" description="EV mode (MG2 alone) up to this wheel torque demand; above it the engine is started" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="5000.0"/>
    </ScalarVariable>
    <ScalarVariable name="ev_max_speed" valueReference="13" description="EV mode up to this vehicle speed; above it the engine is started" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="0" max="40" start="10.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_stop_wheel_torque" valueReference="14" description="A running engine is stopped when the wheel torque demand falls below this (and speed and SoC allow)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="2500.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_stop_speed" valueReference="15" description="A running engine is stopped on a low demand only below this vehicle speed" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s" min="0" max="40" start="8.0"/>
    </ScalarVariable>
    <ScalarVariable name="evts_wheel_torque" valueReference="16" description="EVT-S (engine near full load) at or above this wheel torque demand" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="9000.0"/>
    </ScalarVariable>
    <ScalarVariable name="evte_wheel_torque" valueReference="17" description="Back from EVT-S to EVT-E below this wheel torque demand (hysteresis)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="7000.0"/>
    </ScalarVariable>
    <ScalarVariable name="evts_engine_speed" valueReference="18" description="Engine speed target in EVT-S (1800 rpm)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="50" max="220" start="188.5"/>
    </ScalarVariable>
    <ScalarVariable name="evts_load_fraction" valueReference="19" description="Engine torque in EVT-S as a fraction of the full-load torque at the present engine speed" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.95"/>
    </ScalarVariable>
    <ScalarVariable name="evte_engine_speed" valueReference="20" description="Engine speed target in EVT-E (1300 rpm, the low-BSFC region of the 8.5 L diesel)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="50" max="220" start="136.1"/>
    </ScalarVariable>
    <ScalarVariable name="evte_engine_torque" valueReference="21" description="Engine brake torque in EVT-E (efficient operating point; limited to full load)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="1300" start="700.0"/>
    </ScalarVariable>
    <ScalarVariable name="idle_speed" valueReference="22" description="Engine idle speed: the cranking target; the start is complete at 95 % of it (650 rpm)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="20" max="150" start="68.07"/>
    </ScalarVariable>
    <ScalarVariable name="start_fuel_speed" valueReference="23" description="During the start, fuel is injected only at or above this engine speed (must be at or above the diesel's 35 rad/s firing speed)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" max="150" start="40.0"/>
    </ScalarVariable>
    <ScalarVariable name="crank_torque" valueReference="24" description="Largest MG1 torque while cranking the engine" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="400" start="200.0"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_stop_torque" valueReference="25" description="MG1 braking torque that pulls a fuel-cut engine down to rest" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="400" start="100.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_stopped_speed" valueReference="26" description="The engine counts as stopped at or below this speed" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" min="0" max="20" start="0.5"/>
    </ScalarVariable>
    <ScalarVariable name="speed_kp" valueReference="27" description="Proportional gain of the engine speed loop (carrier torque per engine speed error)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m.s/rad" min="0" max="10000" start="30.0"/>
    </ScalarVariable>
    <ScalarVariable name="speed_ki" valueReference="28" description="Integral gain of the engine speed loop" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m/rad" min="0" max="100000" start="60.0"/>
    </ScalarVariable>
    <ScalarVariable name="tcrl_enabled" valueReference="29" description="Enable the torque changing rate limitation (TCRL, section 5.3); false = the original strategy" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="false"/>
    </ScalarVariable>
    <ScalarVariable name="jerk_threshold" valueReference="30" description="TCRL is activated when the measured jerk magnitude (or, with tcrl_predictive, the jerk bound of the requested torque changes) exceeds this" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s3" min="0" max="1000" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="tcrl_target_jerk" valueReference="31" description="Jerk the rate-limit corridors are sized for: the relative torque changing rate budget is sum |U_i| = tcrl_target_jerk i0 LHS / R_t" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m/s3" min="0.01" max="1000" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="tcrl_hold_time" valueReference="32" description="TCRL stays active this long after the last activation" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0" max="1000" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="tcrl_predictive" valueReference="33" description="Also activate TCRL when the requested torque changes of one sample would give a jerk bound above jerk_threshold (else only the measured jerk activates it, as in the paper)" causality="parameter" variability="fixed" initial="exact">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_torque_demand" valueReference="34" description="Wheel torque demand, all wheels together (from Driver; positive = propel, negative = brake)" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vehicle_speed" valueReference="35" description="Vehicle speed" causality="input" variability="continuous">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_speed" valueReference="36" description="Engine (PG1 carrier) speed" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_speed" valueReference="37" description="MG1 (PG1 sun) speed" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_speed" valueReference="38" description="MG2 (PG2 sun) speed" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_soc" valueReference="39" description="Battery state of charge" causality="input" variability="continuous">
      <Real unit="1" min="0" max="1" start="0.6"/>
    </ScalarVariable>
    <ScalarVariable name="jerk" valueReference="40" description="Measured vehicle jerk (from the plant)" causality="input" variability="continuous">
      <Real unit="m/s3" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="fuel_rate_command" valueReference="41" description="Fuel rate: the steady-state fuel for engine_torque_command at the measured engine speed (DieselMve calibration), zero while cranking below start_fuel_speed and after fuel cut" causality="output" variability="discrete" initial="calculated">
      <Real unit="kg/s" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_load" valueReference="42" description="MG1 load signal -1..1: mg1_torque_command over MG1's envelope at mg1_speed (positive cranks the engine)" causality="output" variability="discrete" initial="calculated">
      <Real unit="1" min="-1" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_load" valueReference="43" description="MG2 load signal -1..1: mg2_torque_command over MG2's envelope at mg2_speed (negative = regeneration)" causality="output" variability="discrete" initial="calculated">
      <Real unit="1" min="-1" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="brake_pressure" valueReference="44" description="Brake cylinder pressure: the braking demand MG2 cannot take (envelope, SoC), or the standstill hold, over brake_gain" causality="output" variability="discrete" initial="calculated">
      <Real unit="Pa" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="45" description="Operating mode: 0 stop, 1 EV, 2 engine start (MG1 cranks), 3 EVT-S, 4 EVT-E, 5 regenerative braking, 6 engine stop" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="6"/>
    </ScalarVariable>
    <ScalarVariable name="tcrl_active" valueReference="46" description="TCRL is limiting the source torque rates in this sample" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque_demand" valueReference="47" description="Engine brake torque requested by the mode rules, before rate limiting" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_torque_demand" valueReference="48" description="MG1 torque requested by the mode rules (motor convention), before rate limiting" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_torque_demand" valueReference="49" description="MG2 torque requested by the mode rules (motor convention), before rate limiting" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque_command" valueReference="50" description="Engine brake torque commanded after rate limiting (equals the demand while TCRL is inactive)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_torque_command" valueReference="51" description="MG1 torque commanded after rate limiting" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_torque_command" valueReference="52" description="MG2 torque commanded after rate limiting" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="engine_rate_limit" valueReference="53" description="TCRL corridor of the engine torque rate in this sample (applied while tcrl_active)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m/s" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="mg1_rate_limit" valueReference="54" description="TCRL corridor of the MG1 torque rate in this sample (applied while tcrl_active)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m/s" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="mg2_rate_limit" valueReference="55" description="TCRL corridor of the MG2 torque rate in this sample (applied while tcrl_active)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m/s" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="predicted_jerk" valueReference="56" description="Jerk bound of the requested (unlimited) source torque changes of this sample: R_t/i0 sum |U_i| / LHS (eqs. 16-19)" causality="output" variability="discrete" initial="calculated">
      <Real unit="m/s3" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_speed_target" valueReference="57" description="Engine speed target of the MG1 speed loop (0 when no loop runs)" causality="output" variability="discrete" initial="calculated">
      <Real unit="rad/s" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="regen_entry_wheel_torque" valueReference="58" description="Regenerative braking starts when the wheel torque demand falls below minus this (and ends when it exceeds plus this); smaller decelerating demands are served by MG2 in the current mode, so a cruise demand that wanders around zero does not toggle braking and stop the engine" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="100000" start="1000.0"/>
    </ScalarVariable>
    <ScalarVariable name="soc_target" valueReference="59" description="State of charge that EVT-E sustains: below it the engine charges harder, above it less (see evte_soc_gain)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.6"/>
    </ScalarVariable>
    <ScalarVariable name="evte_soc_gain" valueReference="60" description="Charge sustaining: the EVT-E engine torque is evte_engine_torque - evte_soc_gain (SoC - soc_target), within zero and full load; 0 holds evte_engine_torque whatever the SoC (the battery then charges on every EVT-E stretch)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="N.m" min="0" max="1000000" start="20000.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="41"/>
      <Unknown index="42"/>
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
    </Outputs>
    <InitialUnknowns>
      <Unknown index="41"/>
      <Unknown index="42"/>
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
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
