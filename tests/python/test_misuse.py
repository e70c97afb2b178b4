"""Misuse sequences: each runs in a fresh Python process, so a crash of the FMU (segfault,
abort, panic across the FFI boundary) is a test failure instead of a dead pytest. The snippets
print the raw fmi2Status values and the logged messages; the assertions are made here."""

import math

import pytest

from fmu_tools import ERROR, OK, assert_logged, pick, run


def real_input(md):
    v = pick(md, lambda v: v.causality == "input" and v.type == "Real")
    if v is None:
        pytest.skip(f"{md.modelName} has no Real input")
    return v


def test_do_step_before_initialization(fmu):
    r = run(fmu, """
fmu, log = new()
s1 = do_step(fmu, 0.0, 0.1)
m1 = list(log.messages); log.clear()
fmu2, log2 = new('second')
fmu2.setupExperiment(startTime=0.0)
fmu2.enterInitializationMode()
s2 = do_step(fmu2, 0.0, 0.1)
emit(instantiated=s1, init_mode=s2, log1=m1, log2=log2.messages, done=1)
""")
    assert r["instantiated"] == ERROR
    assert r["init_mode"] == ERROR
    assert_logged(r, "log1", "fmi2DoStep", "Instantiated")
    assert_logged(r, "log2", "fmi2DoStep", "InitializationMode")


def test_illegal_call_puts_the_instance_in_the_error_state(fmu):
    """FMI 2.0 (section 2.1.3 and the CS state machine): a function that returns fmi2Error
    leaves the instance in the error state, where only get, reset, set/free FMU state and free
    are allowed. The brief of this crate says the same."""
    r = run(fmu, """
fmu, log = new()
s_bad = do_step(fmu, 0.0, 0.1)           # illegal in Instantiated -> fmi2Error
s_setup = status(fmu.setupExperiment, startTime=0.0)
s_enter = status(fmu.enterInitializationMode)
emit(bad=s_bad, setup=s_setup, enter=s_enter, log=log.messages, done=1)
""")
    assert r["bad"] == ERROR
    assert (r["setup"], r["enter"]) == (ERROR, ERROR), (
        "after fmi2DoStep returned fmi2Error for an illegal call sequence, the instance still "
        f"accepted fmi2SetupExperiment -> {r['setup']} and fmi2EnterInitializationMode -> "
        f"{r['enter']} (expected fmi2Error in the Error state). Log: {r['log']}"
    )


def test_double_free_instance_and_calls_on_a_freed_instance(fmu):
    r = run(fmu, """
from ctypes import c_void_p
fmu, log = initialized()
c = fmu.component
free = fmu._functions['fmi2FreeInstance']
free(c)
free(c)                                   # double free: must be refused, not crash
s_step = do_step(fmu, 0.0, 0.1)           # use after free: refused
s_get = getr(fmu, 1 if 1 in VR.values() else min(VR.values()))[0]
free(None)                                # NULL: no-op
# the library still works
other, _ = initialized('other')
s_other = do_step(other, 0.0, 0.1)
other.terminate(); other.freeInstance()
emit(step=s_step, get=s_get, other=s_other, done=1)
""")
    assert r["step"] == ERROR
    assert r["get"] == ERROR
    assert r["other"] == OK


def test_set_constant_after_init(fmu):
    const = pick(fmu.md, lambda v: v.variability == "constant" and v.type == "Real")
    if const is None:
        pytest.skip(f"{fmu.name} declares no Real constant")
    r = run(fmu, """
fmu, log = new()
s_before = setr(fmu, vr, 1.0)
fmu, log = initialized()
s_after = setr(fmu, vr, 1.0)
emit(before=s_before, after=s_after, log=log.messages, done=1)
""", vr=const.valueReference)
    assert (r["before"], r["after"]) == (ERROR, ERROR)
    assert_logged(r, "log", "fmi2SetReal", const.name)


def test_set_output_before_and_after_init(fmu):
    out = pick(fmu.md, lambda v: v.causality == "output" and v.type == "Real")
    r = run(fmu, """
fmu, log = new()
s_before = setr(fmu, vr, 1.0)
fmu, log = initialized()
_, v0 = getr(fmu, vr)
s_after = setr(fmu, vr, v0 + 1.0)
s_get, v1 = getr(fmu, vr)                 # get is allowed in the Error state
emit(before=s_before, after=s_after, get=s_get, v0=v0, v1=v1, log=log.messages, done=1)
""", vr=out.valueReference)
    assert (r["before"], r["after"]) == (ERROR, ERROR)
    assert r["get"] == OK and r["v1"] == r["v0"], "a refused set must not change the value"
    assert_logged(r, "log", "fmi2SetReal", out.name)


def test_set_fixed_parameter_after_init_and_tunable_parameter_works(fmu):
    fixed = pick(fmu.md, lambda v: v.causality == "parameter" and v.variability == "fixed"
                 and v.type == "Real")
    tunable = pick(fmu.md, lambda v: v.causality == "parameter" and v.variability == "tunable"
                   and v.type == "Real")
    if fixed is None:
        pytest.skip(f"{fmu.name} has no fixed Real parameter")
    r = run(fmu, """
fmu, log = new()
s_before = setr(fmu, fixed, fixed_start)   # allowed before init
fmu, log = initialized()
s_after = setr(fmu, fixed, fixed_start)
s_get, v = getr(fmu, fixed)
s_step = do_step(fmu, 0.0, 0.1)            # Error state
s_tun = None
if tunable is not None:
    t, _ = initialized('tunable')
    s_tun = setr(t, tunable, tunable_start)
    s_tun_step = do_step(t, 0.0, 0.1)
    s_tun = [s_tun, s_tun_step]
emit(before=s_before, after=s_after, get=s_get, v=v, step=s_step, tun=s_tun,
     log=log.messages, done=1)
""", fixed=fixed.valueReference, fixed_start=float(fixed.start),
        tunable=tunable.valueReference if tunable else None,
        tunable_start=float(tunable.start) if tunable else None)
    assert r["before"] == OK
    assert r["after"] == ERROR
    assert r["get"] == OK and r["v"] == float(fixed.start)
    assert r["step"] == ERROR
    assert_logged(r, "log", "fmi2SetReal", fixed.name, "fixed parameter")
    if tunable is not None:
        assert r["tun"] == [OK, OK], f"setting tunable {tunable.name} after init"


def test_stepping_after_an_error_and_recovery_by_reset(fmu):
    inp = real_input(fmu.md)
    r = run(fmu, """
fmu, log = initialized()
s_nan = setr(fmu, vr, float('nan'))
log.clear()
s_step = do_step(fmu, 0.0, 0.1)
step_log = list(log.messages)
s_get = getr(fmu, vr)[0]
s_set = setr(fmu, vr, 0.0)
s_term = status(fmu.terminate)
s_reset = status(fmu.reset)
init(fmu)
s_step2 = do_step(fmu, 0.0, 0.1)
emit(nan=s_nan, step=s_step, step_log=step_log, get=s_get, set=s_set, term=s_term,
     reset=s_reset, step2=s_step2, done=1)
""", vr=inp.valueReference)
    assert r["nan"] == ERROR
    assert r["step"] == ERROR
    assert_logged(r, "step_log", "fmi2DoStep", "Error")
    assert r["get"] == OK
    assert r["set"] == ERROR
    assert r["term"] == ERROR
    assert r["reset"] == OK
    assert r["step2"] == OK


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_input_is_refused(fmu, bad):
    inp = real_input(fmu.md)
    r = run(fmu, """
x = float(bad)
fmu, log = new()
s_before = setr(fmu, vr, x)
fmu, log = initialized()
s_after = setr(fmu, vr, x)
s_get, v = getr(fmu, vr)
emit(before=s_before, after=s_after, get=s_get, v=repr(v), log=log.messages, done=1)
""", vr=inp.valueReference, bad=bad)
    assert (r["before"], r["after"]) == (ERROR, ERROR)
    assert r["get"] == OK and math.isfinite(float(r["v"])), "the NaN must not be stored"
    assert_logged(r, "log", "fmi2SetReal", inp.name)


def test_wrong_current_communication_point(fmu):
    r = run(fmu, """
res = {}
fmu, log = initialized()
res['ahead'] = do_step(fmu, 0.5, 0.1)
res['ahead_log'] = log.messages
fmu, log = initialized('b')
res['first'] = do_step(fmu, 0.0, 0.1)
res['behind'] = do_step(fmu, 0.0, 0.1)     # repeats the step: time is 0.1 now
# a host that accumulates t += h drifts by a few ulps: that is not a wrong time
fmu, log = initialized('c')
t, h, drift = 0.0, 0.1, []
for i in range(200):
    drift.append(do_step(fmu, t, h))
    t += h
res['drift'] = sorted(set(drift))
emit(done=1, **res)
""")
    assert r["ahead"] == ERROR
    assert_logged(r, "ahead_log", "fmi2DoStep", "currentCommunicationPoint")
    assert r["first"] == OK
    assert r["behind"] == ERROR
    assert r["drift"] == [OK]


@pytest.mark.parametrize("h", ["0.0", "-0.01", "-0.0", "nan", "inf"])
def test_non_positive_or_non_finite_step_size(fmu, h):
    r = run(fmu, """
fmu, log = initialized()
s = do_step(fmu, 0.0, float(h))
s_after = do_step(fmu, 0.0, 0.1)           # Error state now
emit(s=s, after=s_after, log=log.messages, done=1)
""", h=h)
    assert r["s"] == ERROR
    assert r["after"] == ERROR
    assert_logged(r, "log", "fmi2DoStep")


def test_step_beyond_stop_time(fmu):
    r = run(fmu, """
fmu, log = initialized(stop=1.0)
s_ok = do_step(fmu, 0.0, 1.0)
s_beyond = do_step(fmu, 1.0, 0.1)
emit(ok=s_ok, beyond=s_beyond, log=log.messages, done=1)
""")
    assert r["ok"] == OK
    assert r["beyond"] == ERROR
    assert_logged(r, "log", "fmi2DoStep", "stop time")


def test_unknown_value_reference_and_wrong_type(fmu):
    unknown = max(v.valueReference for v in fmu.md.modelVariables) + 1000
    real = pick(fmu.md, lambda v: v.type == "Real" and v.causality == "output")
    r = run(fmu, """
from fmpy.fmi2 import fmi2ValueReference, fmi2Boolean, fmi2Integer
res = {}
fmu, log = initialized()
res['get'] = getr(fmu, unknown)[0]
res['log'] = log.messages
fmu, log = initialized('b')
res['set'] = setr(fmu, unknown, 1.0)
fmu, log = new('c')
res['set_before_init'] = setr(fmu, unknown, 1.0)
fmu, log = initialized('d')
out = (fmi2Integer * 1)()
res['get_int_of_real'] = raw(fmu, 'fmi2GetInteger', fmu.component,
                             (fmi2ValueReference * 1)(real), 1, out)
fmu, log = initialized('e')
res['get_bool_of_real'] = raw(fmu, 'fmi2GetBoolean', fmu.component,
                              (fmi2ValueReference * 1)(real), 1, (fmi2Boolean * 1)())
emit(done=1, **res)
""", unknown=unknown, real=real.valueReference)
    assert r["get"] == ERROR
    assert_logged(r, "log", "fmi2GetReal", str(unknown))
    assert r["set"] == ERROR
    assert r["set_before_init"] == ERROR
    assert r["get_int_of_real"] == ERROR
    assert r["get_bool_of_real"] == ERROR


def test_parameter_outside_its_range(fmu):
    params = [v for v in fmu.md.modelVariables
              if v.causality == "parameter" and v.type == "Real"
              and (v.min is not None or v.max is not None)]
    if not params:
        pytest.skip(f"{fmu.name} has no Real parameter with a range")
    cases = []
    for v in params:
        lo = None if v.min is None else float(v.min)
        hi = None if v.max is None else float(v.max)
        if hi is not None:
            cases.append([v.name, v.valueReference, hi + max(abs(hi), 1.0) * 0.5, "above"])
            cases.append([v.name, v.valueReference, hi, "at max"])
        if lo is not None:
            cases.append([v.name, v.valueReference, lo - max(abs(lo), 1.0) * 0.5, "below"])
            cases.append([v.name, v.valueReference, lo, "at min"])
    r = run(fmu, """
out = []
for name, vr, x, kind in cases:
    fmu, log = new(name)
    s = setr(fmu, vr, x)
    s2 = do_step(fmu, 0.0, 0.1) if s == ERROR else None
    out.append([name, kind, x, s, log.messages])
    fmu.freeInstance()
emit(out=out, done=1)
""", cases=cases)
    bad = []
    for name, kind, x, s, msgs in r["out"]:
        expected = OK if kind.startswith("at") else ERROR
        if s != expected:
            bad.append(f"{name} = {x} ({kind}): status {s}, expected {expected}")
        elif s == ERROR and not any(name in m[2] and "range" in m[2] for m in msgs):
            bad.append(f"{name} = {x}: no message naming it and its range: {msgs}")
    assert not bad, "\n".join(bad)


def test_instantiate_refuses_model_exchange_unknown_guid_and_empty_name(fmu):
    r = run(fmu, """
from ctypes import byref
import pathlib
fmu, _ = new()                     # loads the library
uri = pathlib.Path(UNZIP, 'resources').as_uri().encode()
guid = md.guid.encode()
res = {}
for key, name, kind, g in [('me', b'a', 0, guid), ('guid', b'b', 1, b'{00000000-0000-0000-0000-000000000000}'),
                           ('name', b'', 1, guid), ('ok', b'c', 1, guid)]:
    log = LogCollector()
    c = raw(fmu, 'fmi2Instantiate', name, kind, g, uri, byref(log.callbacks), 0, 0)
    res[key] = [c is not None, log.messages]
    if c is not None:
        fmu._functions['fmi2FreeInstance'](c)
emit(done=1, **res)
""")
    assert r["me"][0] is False, "fmi2ModelExchange must give NULL"
    assert r["guid"][0] is False, "an unknown GUID must give NULL"
    assert r["name"][0] is False, "an empty instance name must give NULL"
    assert r["ok"][0] is True
    assert any("co-simulation only" in m[2] for m in r["me"][1]), r["me"][1]
    assert any("unknown GUID" in m[2] for m in r["guid"][1]), r["guid"][1]


def test_null_and_foreign_pointers_are_refused(fmu):
    r = run(fmu, """
from ctypes import c_void_p, byref, c_size_t
res = {}
fmu, log = initialized()
res['step_null'] = raw(fmu, 'fmi2DoStep', None, 0.0, 0.1, 1)
res['step_foreign'] = raw(fmu, 'fmi2DoStep', c_void_p(0x1234), 0.0, 0.1, 1)
res['set_state_null'] = raw(fmu, 'fmi2SetFMUstate', fmu.component, None)
fmu, log = initialized('b')
res['set_state_foreign'] = raw(fmu, 'fmi2SetFMUstate', fmu.component, c_void_p(0x5678))
fmu, log = initialized('c')
st = fmu.getFMUstate()
res['free_state'] = status(fmu.freeFMUstate, st)
st2 = c_void_p(st.value) if st.value else c_void_p(0x9999)
res['free_state_null_after'] = st.value is None
fmu2, _ = initialized('d')
res['size_foreign'] = raw(fmu2, 'fmi2SerializedFMUstateSize', fmu2.component, c_void_p(0x9999),
                          byref(c_size_t()))
fmu3, _ = initialized('e')
res['get_null_array'] = raw(fmu3, 'fmi2GetReal', fmu3.component, None, 1, None)
emit(done=1, **res)
""")
    assert r["step_null"] == ERROR
    assert r["step_foreign"] == ERROR
    assert r["set_state_null"] == ERROR
    assert r["set_state_foreign"] == ERROR
    assert r["free_state"] == OK
    assert r["free_state_null_after"] is True
    assert r["size_foreign"] == ERROR
    assert r["get_null_array"] == ERROR


def test_terminate_then_step_and_reset(fmu):
    r = run(fmu, """
fmu, log = initialized()
a = do_step(fmu, 0.0, 0.1)
b = status(fmu.terminate)
c = do_step(fmu, 0.1, 0.1)
d = status(fmu.reset)
init(fmu)
e = do_step(fmu, 0.0, 0.1)
emit(a=a, b=b, c=c, d=d, e=e, log=log.messages, done=1)
""")
    assert [r[k] for k in "abcde"] == [OK, OK, ERROR, OK, OK]
    assert_logged(r, "log", "fmi2DoStep", "Terminated")
