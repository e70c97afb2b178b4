"""Helper to draft a modelDescription XML from a compact table (run once, then edit the XML,
which is the source of truth). Usage: python3 tools/mdgen.py spec.py > modelDescription/X.xml"""
import sys, runpy

UNITS = {
    "kg": dict(kg=1), "m": dict(m=1), "kg.m2": dict(kg=1, m=2), "m2": dict(m=2),
    "kg/m3": dict(kg=1, m=-3), "s/m": dict(s=1, m=-1), "m/s2": dict(m=1, s=-2), "s": dict(s=1),
    "m/s": dict(m=1, s=-1), "N.m": dict(kg=1, m=2, s=-2), "rad": dict(rad=1),
    "m/s3": dict(m=1, s=-3), "N": dict(kg=1, m=1, s=-2), "J": dict(kg=1, m=2, s=-2),
    "W": dict(kg=1, m=2, s=-3), "rad/s": dict(rad=1, s=-1), "rad/s2": dict(rad=1, s=-2), "rad/s3": dict(rad=1, s=-3),
    "A": dict(A=1), "V": dict(kg=1, m=2, s=-3, A=-1), "Ohm": dict(kg=1, m=2, s=-3, A=-2),
    "H": dict(kg=1, m=2, s=-2, A=-2), "F": dict(kg=-1, m=-2, s=4, A=2), "A.s": dict(s=1, A=1),
    "kg/s": dict(kg=1, s=-1), "ml": dict(m=3, factor=1e-6), "kg/l": dict(kg=1, m=-3, factor=1000),
    "g/kWh": dict(kg=1, m=-2, s=2, factor=1/3.6e9), "Pa": dict(kg=1, m=-1, s=-2),
    "1": dict(), "N.m/s": dict(kg=1, m=2, s=-3), "N.m/Pa": dict(m=3), "V.s/rad": dict(kg=1, m=2, s=-2, A=-1, rad=-1),
    "1/s": dict(s=-1), "m/s4": dict(m=1, s=-4), "A.h": dict(s=1, A=1, factor=3600),
    "km/h": dict(m=1, s=-1, factor=1/3.6), "N.m.s/m": dict(kg=1, m=1, s=-1), "N.m/m": dict(kg=1, m=1, s=-2),
}

def main():
    spec = runpy.run_path(sys.argv[1])
    vars_ = spec["VARIABLES"]
    used = sorted({v[3] for v in vars_ if v[1] == "Real"})
    out = []
    w = out.append
    w('<?xml version="1.0" encoding="UTF-8"?>')
    w(f'<fmiModelDescription fmiVersion="2.0" modelName="{spec["NAME"]}" guid="@GUID@"')
    w(f'  description="{spec["DESCRIPTION"]}"')
    w('  generationTool="hevfmu" variableNamingConvention="flat" numberOfEventIndicators="0">')
    w(f'  <CoSimulation modelIdentifier="{spec["NAME"]}" canHandleVariableCommunicationStepSize="true"')
    w('    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true"')
    w('    canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false"')
    w('    providesDirectionalDerivative="false"/>')
    w('  <UnitDefinitions>')
    for u in used:
        d = dict(UNITS[u])
        factor = d.pop("factor", None)
        attrs = " ".join(f'{k}="{v}"' for k, v in d.items())
        if factor is not None:
            attrs += f' factor="{factor:.10g}"'
        w(f'    <Unit name="{u}"><BaseUnit {attrs}/></Unit>' if attrs else f'    <Unit name="{u}"/>')
    w('  </UnitDefinitions>')
    w('  <LogCategories>')
    for c, d in [("logEvents", "Events: shifts, mode changes, held at rest"), ("logStatusWarning", "Warnings: clamped inputs"), ("logStatusError", "Errors: illegal calls, bad values"), ("logAll", "Everything, including debug detail")]:
        w(f'    <Category name="{c}" description="{d}"/>')
    w('  </LogCategories>')
    de = spec["DEFAULT_EXPERIMENT"]
    w(f'  <DefaultExperiment startTime="0" stopTime="{de[0]}" stepSize="{de[1]}"/>')
    w('  <ModelVariables>')
    outputs = []
    for i, v in enumerate(vars_, start=1):
        name, ty, caus, unit, start, desc = v[:6]
        extra = v[6] if len(v) > 6 else {}
        var = extra.get("variability")
        if var is None:
            if caus == "parameter":
                var = "fixed"
            elif ty == "Real":
                var = "continuous"
            else:
                var = "discrete"
        attrs = f'name="{name}" valueReference="{i}" description="{desc}" causality="{caus}" variability="{var}"'
        if caus == "parameter":
            attrs += ' initial="exact"'
        if caus == "output":
            attrs += ' initial="calculated"'
            outputs.append(i)
        tattrs = ""
        if ty == "Real":
            tattrs += f' unit="{unit}"'
        for k in ("min", "max"):
            if k in extra:
                tattrs += f' {k}="{extra[k]}"'
        if start is not None:
            if ty == "Boolean":
                start = "true" if start else "false"
            tattrs += f' start="{start}"'
        w(f'    <ScalarVariable {attrs}>')
        w(f'      <{ty}{tattrs}/>')
        w('    </ScalarVariable>')
    w('  </ModelVariables>')
    w('  <ModelStructure>')
    w('    <Outputs>')
    for i in outputs:
        w(f'      <Unknown index="{i}"/>')
    w('    </Outputs>')
    w('    <InitialUnknowns>')
    for i in outputs:
        w(f'      <Unknown index="{i}"/>')
    w('    </InitialUnknowns>')
    w('  </ModelStructure>')
    w('</fmiModelDescription>')
    print("\n".join(out))

main()
