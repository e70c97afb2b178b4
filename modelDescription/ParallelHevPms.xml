<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="ParallelHevPms" guid="@GUID@"
  description="Rule-based power management of the parallel HEV (Eckert et al.): EV below the rear-motor envelope, engine joins above it, SoC latch, 20 % regenerative braking, speed-scheduled gears with 5 km/h hysteresis"
  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="ParallelHevPms" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"
    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="1"/>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="km/h"><BaseUnit m="1" s="-1" factor="0.2777777778"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="Events: gear schedule, mode and SoC-latch changes"/>
    <Category name="logStatusWarning" description="Warnings: clamped inputs"/>
    <Category name="logStatusError" description="Errors: illegal calls, bad values"/>
    <Category name="logAll" description="Everything, including debug detail"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="1369" stepSize="0.01"/>
  <ModelVariables>
    <ScalarVariable name="configuration" valueReference="1" description="Propulsion configuration: 0 conventional (engine only), 1 differential (one rear motor through a differential), 2 in_wheel (two rear in-wheel motors)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="0" max="2" start="2"/>
    </ScalarVariable>
    <ScalarVariable name="motor_variant" valueReference="2" description="Rear motor: 5 (5 kW, 50 N.m, 4000 rpm) or 12 (12 kW, 200 N.m, 1500 rpm)" causality="parameter" variability="fixed" initial="exact">
      <Integer min="5" max="12" start="12"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_radius" valueReference="3" description="Tyre effective radius (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="m" min="0.05" max="2" start="0.2876"/>
    </ScalarVariable>
    <ScalarVariable name="differential_ratio" valueReference="4" description="Differential ratio N_d of the front final drive and of the rear motor differential (Table 1)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.1" max="50" start="4.87"/>
    </ScalarVariable>
    <ScalarVariable name="eta_td" valueReference="5" description="Driveline efficiency eta_td of gearbox + differential (not given by the paper; 0.95 assumed)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.5" max="1" start="0.95"/>
    </ScalarVariable>
    <ScalarVariable name="upshift_1_2" valueReference="6" description="Vehicle speed of the 1->2 upshift" causality="parameter" variability="fixed" initial="exact">
      <Real unit="km/h" min="1" max="300" start="20.0"/>
    </ScalarVariable>
    <ScalarVariable name="upshift_2_3" valueReference="7" description="Vehicle speed of the 2->3 upshift" causality="parameter" variability="fixed" initial="exact">
      <Real unit="km/h" min="1" max="300" start="35.0"/>
    </ScalarVariable>
    <ScalarVariable name="upshift_3_4" valueReference="8" description="Vehicle speed of the 3->4 upshift" causality="parameter" variability="fixed" initial="exact">
      <Real unit="km/h" min="1" max="300" start="50.0"/>
    </ScalarVariable>
    <ScalarVariable name="upshift_4_5" valueReference="9" description="Vehicle speed of the 4->5 upshift" causality="parameter" variability="fixed" initial="exact">
      <Real unit="km/h" min="1" max="300" start="65.0"/>
    </ScalarVariable>
    <ScalarVariable name="downshift_offset" valueReference="10" description="Downshift n->n-1 happens below the n-1->n upshift speed minus this offset (paper: 5 km/h)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="km/h" min="0" max="100" start="5.0"/>
    </ScalarVariable>
    <ScalarVariable name="soc_min" valueReference="11" description="Battery use stops when the SoC falls to this value (paper: 60 % discharge limit)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.4"/>
    </ScalarVariable>
    <ScalarVariable name="soc_resume_delta" valueReference="12" description="Battery use resumes once the SoC is back at soc_min + soc_resume_delta, recharged by regenerative braking (paper: 3 %)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0.001" max="1" start="0.03"/>
    </ScalarVariable>
    <ScalarVariable name="regen_fraction" valueReference="13" description="Regenerative torque limit as a fraction of the motoring torque curve (paper: 20 %)" causality="parameter" variability="fixed" initial="exact">
      <Real unit="1" min="0" max="1" start="0.2"/>
    </ScalarVariable>
    <ScalarVariable name="sample_time" valueReference="14" description="Internal step: the SoC latch and the gear schedule are updated once per step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="s" min="0.0001" max="1" start="0.01"/>
    </ScalarVariable>
    <ScalarVariable name="wheel_torque_demand" valueReference="15" description="Wheel torque demand, all wheels together (from Driver; negative = braking)" causality="input" variability="continuous">
      <Real unit="N.m" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="vehicle_speed" valueReference="16" description="Vehicle speed" causality="input" variability="continuous">
      <Real unit="m/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="battery_soc" valueReference="17" description="Battery state of charge" causality="input" variability="continuous">
      <Real unit="1" min="0" max="1" start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_speed" valueReference="18" description="Engine crankshaft speed (for the throttle map)" causality="input" variability="continuous">
      <Real unit="rad/s" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="gear" valueReference="19" description="Gear actually engaged (0 = neutral or shifting)" causality="input" variability="discrete">
      <Integer min="0" max="5" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="throttle" valueReference="20" description="Engine throttle 0..1: inversion of T = T_ct + u (T_wot - T_ct) at the engine speed for the engine's torque share" causality="output" variability="discrete" initial="calculated">
      <Real unit="1" min="0" max="1"/>
    </ScalarVariable>
    <ScalarVariable name="gear_request" valueReference="21" description="Requested gear 0..5 (0 = neutral while the engine is off or the car stands)" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="5"/>
    </ScalarVariable>
    <ScalarVariable name="motor_torque_request" valueReference="22" description="Shaft torque request per rear motor (negative = regeneration); 0 in the conventional configuration" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="brake_torque_request" valueReference="23" description="Friction brake torque at the wheels, all wheels together (magnitude)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m" min="0"/>
    </ScalarVariable>
    <ScalarVariable name="engine_on" valueReference="24" description="Engine running (fuel on)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="25" description="Operating mode: 0 stop, 1 EV, 2 engine only, 3 hybrid, 4 regenerative braking (friction brakes add what regen cannot), 5 friction braking only" causality="output" variability="discrete" initial="calculated">
      <Integer min="0" max="5"/>
    </ScalarVariable>
    <ScalarVariable name="engine_torque_request" valueReference="26" description="Engine torque for the engine's share of the demand, eq. 12 (before the WOT limit)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="motor_wheel_torque_limit" valueReference="27" description="Motoring envelope of the rear motors at the wheels at the present speed (0 when the battery is disabled or conventional)" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="regen_wheel_torque_limit" valueReference="28" description="Regenerative braking limit of the rear motors at the wheels at the present speed" causality="output" variability="discrete" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <ScalarVariable name="battery_enabled" valueReference="29" description="False while the SoC latch keeps the battery from propelling (always false in the conventional configuration)" causality="output" variability="discrete" initial="calculated">
      <Boolean/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="20"/>
      <Unknown index="21"/>
      <Unknown index="22"/>
      <Unknown index="23"/>
      <Unknown index="24"/>
      <Unknown index="25"/>
      <Unknown index="26"/>
      <Unknown index="27"/>
      <Unknown index="28"/>
      <Unknown index="29"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
