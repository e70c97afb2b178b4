"""Logger callback: errors name the function and the state; warnings only reach the host when
their category is enabled. Run in subprocesses (a bad format string would crash the host)."""

from fmu_tools import ERROR, OK, WARNING, assert_logged, run


def test_illegal_calls_log_function_and_state_even_with_logging_off(fmu):
    r = run(fmu, """
res = {}
fmu, log = new(logging_on=False)
s = status(fmu.setDebugLogging, False, [])     # everything off
res['exit_in_instantiated'] = raw(fmu, 'fmi2ExitInitializationMode', fmu.component)
res['log_a'] = list(log.messages); log.clear()
fmu.reset()  # the illegal call left the instance in the Error state
init(fmu)
res['enter_in_step_complete'] = raw(fmu, 'fmi2EnterInitializationMode', fmu.component)
res['log_b'] = list(log.messages); log.clear()
fmu2, log2 = initialized('b')
fmu2.terminate()
res['step_in_terminated'] = do_step(fmu2, 0.0, 0.1)
res['log_c'] = log2.messages
res['instance_names'] = None
emit(done=1, debug=s, **res)
""")
    assert r["debug"] == OK
    assert r["exit_in_instantiated"] == ERROR
    assert_logged(r, "log_a", "fmi2ExitInitializationMode", "Instantiated")
    assert r["enter_in_step_complete"] == ERROR
    assert_logged(r, "log_b", "fmi2EnterInitializationMode", "StepComplete")
    assert r["step_in_terminated"] == ERROR
    assert_logged(r, "log_c", "fmi2DoStep", "Terminated")
    for key in ("log_a", "log_b", "log_c"):
        assert all(m[1] == "logStatusError" for m in r[key]), r[key]


def test_unknown_log_category_is_an_error_and_percent_signs_are_not_formats(fmu):
    r = run(fmu, """
fmu, log = new()
s = status(fmu.setDebugLogging, True, ['%s%n%s%p'])
emit(s=s, log=log.messages, done=1)
""")
    assert r["s"] == ERROR
    assert_logged(r, "log", "fmi2SetDebugLogging", "%s%n%s%p")


WARN_SNIPPET = """
def run_case(logging_on, calls, steps=50, reset_and_rerun=False):
    fmu, log = new(logging_on=logging_on)
    debug = [status(fmu.setDebugLogging, on, cats) for on, cats in calls]
    def one_run():
        init(fmu)
        fmu.setReal([VR['brake_torque']], [-5.0])
        st = [do_step(fmu, i * 0.01, 0.01) for i in range(steps)]
        return st
    st = one_run()
    if reset_and_rerun:
        fmu.reset()
        st += one_run()
    warnings = [m for m in log.messages if m[0] == WARNING]
    return dict(debug=debug, statuses=sorted(set(st)), first=st[0], warnings=warnings,
                all=log.messages)
cases = {
    'off': run_case(False, []),
    'warning_category': run_case(False, [(True, ['logStatusWarning'])]),
    'all_categories': run_case(False, [(True, [])]),
    'logAll': run_case(False, [(True, ['logAll'])]),
    'events_only': run_case(False, [(True, ['logEvents'])]),
    'error_only': run_case(False, [(True, ['logStatusError'])]),
    'logging_on_at_instantiate': run_case(True, []),
    'switched_off_again': run_case(True, [(False, ['logStatusWarning', 'logAll'])]),
    'reset_warns_again': run_case(False, [(True, ['logStatusWarning'])], reset_and_rerun=True),
}
emit(done=1, **cases)
"""


def test_brake_torque_warning_only_with_its_category_enabled(vehicle_body):
    r = run(vehicle_body, WARN_SNIPPET)
    expected_count = {
        "off": 0,
        "warning_category": 1,
        "all_categories": 1,
        "logAll": 1,
        "events_only": 0,
        "error_only": 0,
        "logging_on_at_instantiate": 1,
        "switched_off_again": 0,
        "reset_warns_again": 2,  # once per run: fmi2Reset forgets what was warned
    }
    bad = []
    for case, n in expected_count.items():
        c = r[case]
        if c["debug"] != [OK] * len(c["debug"]):
            bad.append(f"{case}: fmi2SetDebugLogging -> {c['debug']}")
        if len(c["warnings"]) != n:
            bad.append(f"{case}: {len(c['warnings'])} warnings delivered, expected {n}: {c['all']}")
        for w in c["warnings"]:
            if w[1] != "logStatusWarning" or "brake_torque" not in w[2]:
                bad.append(f"{case}: unexpected warning {w}")
        if not set(c["statuses"]) <= {OK, WARNING}:
            bad.append(f"{case}: doStep statuses {c['statuses']}")
        if n and c["first"] != WARNING:
            bad.append(f"{case}: the step that clamped returned {c['first']}, not fmi2Warning")
        if any(m[0] == ERROR for m in c["all"]):
            bad.append(f"{case}: errors logged: {c['all']}")
    assert not bad, "\n".join(bad)


def test_no_messages_at_all_in_a_clean_run_with_logging_off(fmu):
    r = run(fmu, """
fmu, log = initialized()
st = [do_step(fmu, i * 0.1, 0.1) for i in range(20)]
emit(st=sorted(set(st)), log=log.messages, done=1)
""")
    assert r["st"] == [OK]
    assert r["log"] == []
