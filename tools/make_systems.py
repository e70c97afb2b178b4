"""Writes systems/<name>/SystemStructure.ssd and parameters.ssv for the shipped studies.
The files it writes are committed; rerun after changing the connections here."""
import os

NS = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
      'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
      'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')

PHEV_COMPONENTS = [
    ("driver", "Driver", [("vehicle_speed", "input", "Real"), ("wheel_torque_demand", "output", "Real"), ("cycle_speed", "output", "Real")]),
    ("pms", "ParallelHevPms", [("wheel_torque_demand", "input", "Real"), ("vehicle_speed", "input", "Real"), ("battery_soc", "input", "Real"),
                               ("engine_speed", "input", "Real"), ("gear", "input", "Integer"), ("throttle", "output", "Real"),
                               ("gear_request", "output", "Integer"), ("motor_torque_request", "output", "Real"),
                               ("brake_torque_request", "output", "Real"), ("engine_on", "output", "Boolean"), ("mode", "output", "Integer")]),
    ("plant", "ParallelHev", [("throttle", "input", "Real"), ("gear_request", "input", "Integer"), ("motor_torque_request", "input", "Real"),
                              ("brake_torque_request", "input", "Real"), ("engine_on", "input", "Boolean"), ("vehicle_speed", "output", "Real"),
                              ("battery_soc", "output", "Real"), ("engine_speed", "output", "Real"), ("gear", "output", "Integer"),
                              ("distance", "output", "Real"), ("fuel_used", "output", "Real")]),
]
# Connection order is the Gauss-Seidel step order: driver, PMS, plant.
PHEV_CONNECTIONS = [
    ("driver", "wheel_torque_demand", "pms", "wheel_torque_demand"),
    ("pms", "throttle", "plant", "throttle"),
    ("pms", "gear_request", "plant", "gear_request"),
    ("pms", "motor_torque_request", "plant", "motor_torque_request"),
    ("pms", "brake_torque_request", "plant", "brake_torque_request"),
    ("pms", "engine_on", "plant", "engine_on"),
    ("plant", "vehicle_speed", "driver", "vehicle_speed"),
    ("plant", "vehicle_speed", "pms", "vehicle_speed"),
    ("plant", "battery_soc", "pms", "battery_soc"),
    ("plant", "engine_speed", "pms", "engine_speed"),
    ("plant", "gear", "pms", "gear"),
]
# vehicle -> (configuration, motor kW, mass kg); Table 2 of the parallel-HEV paper.
PHEV_SYSTEMS = {
    "conventional": (0, 12, 980.0),
    "hev5_dif": (1, 5, 1130.0),
    "hev12_dif": (1, 12, 1130.0),
    "hev5_iw": (2, 5, 1130.0),
    "hev12_iw": (2, 12, 1130.0),
}


def ssd(name, components, connections, stop):
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<ssd:SystemStructureDescription {NS} version="1.0" name="{name}">',
           f'  <ssd:System name="{name}">',
           '    <ssd:ParameterBindings>',
           '      <ssd:ParameterBinding source="resources/parameters.ssv"/>',
           '    </ssd:ParameterBindings>',
           '    <ssd:Elements>']
    for comp, fmu, conns in components:
        out.append(f'      <ssd:Component name="{comp}" source="resources/{fmu}.fmu" type="application/x-fmu-sharedlibrary">')
        out.append('        <ssd:Connectors>')
        for n, kind, ty in conns:
            out.append(f'          <ssd:Connector name="{n}" kind="{kind}"><ssc:{ty}/></ssd:Connector>')
        out.append('        </ssd:Connectors>')
        out.append('      </ssd:Component>')
    out.append('    </ssd:Elements>')
    out.append('    <ssd:Connections>')
    for a, ac, b, bc in connections:
        out.append(f'      <ssd:Connection startElement="{a}" startConnector="{ac}" endElement="{b}" endConnector="{bc}"/>')
    out.append('    </ssd:Connections>')
    out.append('  </ssd:System>')
    out.append(f'  <ssd:DefaultExperiment startTime="0" stopTime="{stop}"/>')
    out.append('</ssd:SystemStructureDescription>')
    return "\n".join(out) + "\n"


def ssv(name, params):
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">',
           '  <ssv:Parameters>']
    for n, ty, v in params:
        out.append(f'    <ssv:Parameter name="{n}"><ssv:{ty} value="{v}"/></ssv:Parameter>')
    out.append('  </ssv:Parameters>')
    out.append('</ssv:ParameterSet>')
    return "\n".join(out) + "\n"


def write(name, ssd_text, ssv_text):
    d = os.path.join("systems", name)
    os.makedirs(os.path.join(d, "resources"), exist_ok=True)
    with open(os.path.join(d, "SystemStructure.ssd"), "w") as f:
        f.write(ssd_text)
    with open(os.path.join(d, "resources", "parameters.ssv"), "w") as f:
        f.write(ssv_text)


for name, (cfg, kw, mass) in PHEV_SYSTEMS.items():
    params = [
        ("plant.configuration", "Integer", cfg), ("plant.motor_variant", "Integer", kw), ("plant.mass", "Real", mass),
        ("pms.configuration", "Integer", cfg), ("pms.motor_variant", "Integer", kw),
        ("driver.mass", "Real", mass),
    ]
    write(name, ssd(name, PHEV_COMPONENTS, PHEV_CONNECTIONS, 1369), ssv(name, params))

# The power-split bus: Driver -> PowerSplitController -> PowerSplitBus, with and without TCRL.
BUS_COMPONENTS = [
    ("driver", "Driver", [("vehicle_speed", "input", "Real"), ("wheel_torque_demand", "output", "Real"), ("cycle_speed", "output", "Real")]),
    ("ctl", "PowerSplitController", [("wheel_torque_demand", "input", "Real"), ("vehicle_speed", "input", "Real"),
                                     ("engine_speed", "input", "Real"), ("mg1_speed", "input", "Real"), ("mg2_speed", "input", "Real"),
                                     ("battery_soc", "input", "Real"), ("jerk", "input", "Real"),
                                     ("fuel_rate_command", "output", "Real"), ("mg1_load", "output", "Real"), ("mg2_load", "output", "Real"),
                                     ("brake_pressure", "output", "Real"), ("mode", "output", "Integer"), ("tcrl_active", "output", "Boolean")]),
    ("plant", "PowerSplitBus", [("fuel_rate_command", "input", "Real"), ("mg1_load", "input", "Real"), ("mg2_load", "input", "Real"),
                                ("brake_pressure", "input", "Real"), ("vehicle_speed", "output", "Real"), ("engine_speed", "output", "Real"),
                                ("mg1_speed", "output", "Real"), ("mg2_speed", "output", "Real"), ("battery_soc", "output", "Real"),
                                ("jerk", "output", "Real")]),
]
BUS_CONNECTIONS = [
    ("driver", "wheel_torque_demand", "ctl", "wheel_torque_demand"),
    ("ctl", "fuel_rate_command", "plant", "fuel_rate_command"),
    ("ctl", "mg1_load", "plant", "mg1_load"),
    ("ctl", "mg2_load", "plant", "mg2_load"),
    ("ctl", "brake_pressure", "plant", "brake_pressure"),
    ("plant", "vehicle_speed", "driver", "vehicle_speed"),
    ("plant", "vehicle_speed", "ctl", "vehicle_speed"),
    ("plant", "engine_speed", "ctl", "engine_speed"),
    ("plant", "mg1_speed", "ctl", "mg1_speed"),
    ("plant", "mg2_speed", "ctl", "mg2_speed"),
    ("plant", "battery_soc", "ctl", "battery_soc"),
    ("plant", "jerk", "ctl", "jerk"),
]
# Table 1 of the bus paper; the driver's loop gains scale with the mass (12 t vs the car's 1.1 t).
BUS_PARAMS = [
    ("driver.cycle", "String", "udds_city"),
    ("driver.mass", "Real", 12000.0), ("driver.wheel_radius", "Real", 0.51), ("driver.drag_area", "Real", 3.6),
    ("driver.rotating_inertia", "Real", 100.0), ("driver.kp", "Real", 1200.0), ("driver.ki", "Real", 240.0),
    ("driver.max_drive_torque", "Real", 30000.0), ("driver.max_brake_torque", "Real", 50000.0),
    ("ctl.brake_gain", "Real", 0.06),
]
for name, tcrl in [("bus_original", False), ("bus_tcrl", True)]:
    params = list(BUS_PARAMS) + ([("ctl.tcrl_enabled", "Boolean", "true")] if tcrl else [])
    write(name, ssd(name, BUS_COMPONENTS, BUS_CONNECTIONS, 864), ssv(name, params))
