"""Instances are independent; FMU states (get/set and serialized) continue bit-identically;
corrupt serialized states are refused without a crash; fmi2Reset reproduces a run exactly.

All comparisons are exact (==): the FMU is deterministic and restores its full state.
Every sequence runs in a subprocess so a crash is a failure, not a dead pytest."""

from fmu_tools import DISCARD, ERROR, OK, WARNING, run

# Inputs as a pure function of the step index and a per-instance scale, within their ranges.
RUN = """
import math
H = 0.01
INPUTS = [v for v in md.modelVariables if v.causality == 'input' and v.type == 'Real']
OUT_R = [v.valueReference for v in md.modelVariables if v.causality == 'output' and v.type == 'Real']
OUT_B = [v.valueReference for v in md.modelVariables if v.causality == 'output' and v.type == 'Boolean']
OUT_I = [v.valueReference for v in md.modelVariables if v.causality == 'output' and v.type in ('Integer', 'Enumeration')]

def _range(v):
    lo = None if v.min is None else float(v.min)
    hi = None if v.max is None else float(v.max)
    base = float(v.start) if v.start is not None else 0.0
    if lo is not None and hi is not None:
        return base, 0.25 * (hi - lo) if base + 0.25 * (hi - lo) <= hi else -0.25 * (hi - lo)
    if lo is not None:
        return max(base, lo), 200.0
    if hi is not None:
        return min(base, hi), -200.0
    return base, 200.0

def set_inputs(fmu, k, scale=1.0):
    if not INPUTS:
        return
    vals = []
    for j, v in enumerate(INPUTS):
        base, amp = _range(v)
        vals.append(base + scale * amp * (0.5 + 0.5 * math.sin(0.05 * k + 1.3 * j)))
    fmu.setReal([v.valueReference for v in INPUTS], vals)

def outputs(fmu):
    o = list(fmu.getReal(OUT_R)) if OUT_R else []
    o += [bool(b) for b in fmu.getBoolean(OUT_B)] if OUT_B else []
    o += list(fmu.getInteger(OUT_I)) if OUT_I else []
    return o

def step(fmu, k, scale=1.0):
    set_inputs(fmu, k, scale)
    s = do_step(fmu, k * H, H)
    assert s in (OK, WARNING), f'doStep({k * H}) -> {s}'
    return outputs(fmu)

def steps(fmu, k0, n, scale=1.0):
    return [step(fmu, k, scale) for k in range(k0, k0 + n)]

def fnv1a(b):
    h = 0xcbf29ce484222325
    for x in b:
        h ^= x
        h = (h * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h
"""


def test_two_instances_stepped_alternately_match_runs_alone(fmu):
    r = run(fmu, RUN + """
N = 300
a, _ = initialized('alone_a'); ra = steps(a, 0, N, 1.0)
b, _ = initialized('alone_b'); rb = steps(b, 0, N, 0.3)
x, _ = initialized('x'); y, _ = initialized('y')
rx, ry = [], []
for k in range(N):
    rx.append(step(x, k, 1.0))
    ry.append(step(y, k, 0.3))
emit(same_a=(rx == ra), same_b=(ry == rb), differ=(ra != rb), done=1)
""")
    assert r["differ"], "the two input scales should give different results"
    assert r["same_a"], "instance A stepped alternately with B differs from A alone"
    assert r["same_b"], "instance B stepped alternately with A differs from B alone"


def test_get_set_fmu_state_continues_bit_identically(fmu):
    r = run(fmu, RUN + """
f, _ = initialized()
steps(f, 0, 150)
st = f.getFMUstate()
first = steps(f, 150, 150)
f.setFMUstate(st)
second = steps(f, 150, 150)
# overwrite the same state object in place (FMI: a non-NULL *FMUstate is reused)
st_again = f.getFMUstate()
f.setFMUstate(st)
third = steps(f, 150, 150)
f.freeFMUstate(st)
emit(same=(first == second), same3=(first == third), done=1)
""")
    assert r["same"], "continuation after fmi2SetFMUstate differs"
    assert r["same3"], "second restore of the same FMU state differs"


def test_serialized_state_continues_bit_identically_in_another_instance(fmu):
    r = run(fmu, RUN + """
f, _ = initialized()
steps(f, 0, 150)
st = f.getFMUstate()
blob = f.serializeFMUstate(st)
blob2 = f.serializeFMUstate(st)
first = steps(f, 150, 150)
blob_later = f.serializeFMUstate(st)           # the snapshot, not the live instance
# restore into the same instance
st_d = f.deSerializeFMUstate(blob)
f.setFMUstate(st_d)
same_inst = steps(f, 150, 150)
# restore into a fresh instance that was only instantiated
g, _ = new('fresh')
st_g = g.deSerializeFMUstate(blob)
g.setFMUstate(st_g)
other_inst = steps(g, 150, 150)
roundtrip = g.serializeFMUstate(st_g)
emit(n=len(blob), deterministic=(blob == blob2 == blob_later), same_inst=(same_inst == first),
     other_inst=(other_inst == first), roundtrip=(roundtrip == blob), done=1)
""")
    assert r["deterministic"], "serializing the same FMU state gave different bytes"
    assert r["same_inst"], "continuation from the deserialized state differs (same instance)"
    assert r["other_inst"], "continuation from the deserialized state differs (fresh instance)"
    assert r["roundtrip"], "deserialize + serialize does not reproduce the bytes"


def test_truncated_or_modified_blobs_are_refused_and_set_state_recovers(fmu):
    r = run(fmu, RUN + """
f, _ = initialized()
steps(f, 0, 100)
st = f.getFMUstate()
blob = f.serializeFMUstate(st)
reference = steps(f, 100, 50)
g, glog = initialized('victim')
steps(g, 0, 100)
good = g.getFMUstate()
results = {'truncated': [], 'flipped': [], 'extended': None}
for n in range(len(blob)):
    results['truncated'].append(status(g.deSerializeFMUstate, blob[:n]))
for i in range(len(blob)):
    b = bytearray(blob); b[i] ^= 0xFF
    results['flipped'].append(status(g.deSerializeFMUstate, bytes(b)))
for i in range(0, len(blob), 7):
    b = bytearray(blob); b[i] ^= 0x01
    results['flipped'].append(status(g.deSerializeFMUstate, bytes(b)))
results['extended'] = status(g.deSerializeFMUstate, blob + b'\\0')
results['garbage'] = status(g.deSerializeFMUstate, bytes(range(256)) * 2)
# the failed calls left g in the Error state ...
in_error = do_step(g, 1.0, H)
# ... and restoring a state taken before recovers it
rec = status(g.setFMUstate, good)
recovered = steps(g, 100, 50)
emit(done=1, in_error=in_error, rec=rec, recovered=(recovered == reference),
     log_sample=glog.messages[:3], **results)
""")
    bad_trunc = [n for n, s in enumerate(r["truncated"]) if s != ERROR]
    assert not bad_trunc, f"truncated blobs of these lengths were not refused: {bad_trunc}"
    bad_flip = [i for i, s in enumerate(r["flipped"]) if s != ERROR]
    assert not bad_flip, f"modified blobs not refused (cases {bad_flip})"
    assert r["extended"] == ERROR
    assert r["garbage"] == ERROR
    assert any("fmi2DeSerializeFMUstate" in m[2] for m in r["log_sample"]), r["log_sample"]
    assert r["in_error"] == ERROR, "a refused blob must leave the instance in the Error state"
    assert r["rec"] == OK
    assert r["recovered"], "continuation after recovery with fmi2SetFMUstate differs"


def test_re_checksummed_payload_mutations_never_crash(fmu):
    """Blobs whose payload is modified and whose checksum is recomputed pass the integrity
    check: they may decode (and then step to whatever) or be refused, but never crash."""
    r = run(fmu, RUN + """
import random
rng = random.Random(1234)
f, _ = initialized()
steps(f, 0, 100)
blob = f.serializeFMUstate(f.getFMUstate())
glen = int.from_bytes(blob[12:16], 'little')
payload_start = 16 + glen + 8 + 1 + 8 + 8
body = blob[:-8]
counts = {}
for trial in range(300):
    b = bytearray(body)
    for _ in range(rng.randint(1, 4)):
        i = rng.randrange(payload_start, len(b))
        b[i] = rng.randrange(256)
    b += fnv1a(b).to_bytes(8, 'little')
    g, _ = new('m%d' % trial)
    s = status(g.deSerializeFMUstate, bytes(b))
    key = 'deser_%d' % s
    if s == OK:
        st = g.deSerializeFMUstate(bytes(b))
        s2 = status(g.setFMUstate, st)
        s3 = do_step(g, 1.0, H) if s2 == OK else None
        key += '_set_%d_step_%s' % (s2, s3)
    counts[key] = counts.get(key, 0) + 1
    g._functions['fmi2FreeInstance'](g.component)
emit(counts=counts, done=1)
""")
    print(r["counts"])
    for key in r["counts"]:
        assert key.startswith(f"deser_{OK}") or key.startswith(f"deser_{ERROR}"), r["counts"]


def test_set_fmu_state_recovers_after_an_error(fmu):
    r = run(fmu, RUN + """
f, _ = initialized()
steps(f, 0, 100)
st = f.getFMUstate()
reference = steps(f, 100, 100)
f.setFMUstate(st)
bad_step = do_step(f, 123.0, H)                # wrong time -> fmi2Error
in_error = do_step(f, 1.0, H)
rec = status(f.setFMUstate, st)
after = steps(f, 100, 100)
emit(bad=bad_step, in_error=in_error, rec=rec, same=(after == reference), done=1)
""")
    assert r["bad"] == ERROR and r["in_error"] == ERROR
    assert r["rec"] == OK
    assert r["same"], "continuation after recovering from fmi2Error with fmi2SetFMUstate differs"


def test_reset_then_rerun_reproduces_the_first_run(fmu):
    params = [v for v in fmu.md.modelVariables
              if v.causality == "parameter" and v.type == "Real" and v.start is not None]
    r = run(fmu, RUN + """
f, _ = initialized()
first = steps(f, 0, 300)
f.terminate()
f.reset()
init(f)
second = steps(f, 0, 300)
# a run with a changed parameter, then reset: the start values are back
changed = None
if PARAMS:
    f.reset()
    name, vr, start, new_value = PARAMS[0]
    f.setupExperiment(startTime=0.0)
    f.setReal([vr], [new_value])
    f.enterInitializationMode(); f.exitInitializationMode()
    changed = steps(f, 0, 300)
    f.reset()
    init(f)
    back = steps(f, 0, 300)
    after_reset_value = f.getReal([vr])[0]
emit(same=(first == second), changed_differs=(changed != first) if changed else None,
     back=(back == first) if changed else None,
     value=after_reset_value if changed else None, done=1)
""", PARAMS=[[p.name, p.valueReference, float(p.start), _changed_value(p)]
             for p in params if _changed_value(p) is not None][:1])
    assert r["same"], "fmi2Reset + the same run does not reproduce the first run"
    if r["back"] is not None:
        assert r["changed_differs"], "the changed parameter had no effect (test is void)"
        assert r["back"], "after fmi2Reset the changed parameter still affects the run"


def _changed_value(p):
    """A value different from the start, inside [min, max], that matters for the physics."""
    start = float(p.start)
    lo = None if p.min is None else float(p.min)
    hi = None if p.max is None else float(p.max)
    for cand in (start * 1.5, start + 1.0, start * 0.5):
        if cand != start and (lo is None or cand >= lo) and (hi is None or cand <= hi):
            return cand
    return None
