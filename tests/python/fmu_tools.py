"""Shared helpers of the Python FMU tests (importable from pytest and from the subprocess
snippets that run the misuse sequences).

Only fmpy and the standard library: no pytest import here, so the snippets stay light.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from ctypes import byref
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.model_description import read_model_description

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
DIST = REPO / "dist"

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def target_dir() -> Path:
    t = os.environ.get("CARGO_TARGET_DIR")
    return Path(t) if t else REPO / "target"


def dist_fmus() -> list[Path]:
    return sorted(DIST.glob("*.fmu"))


# --------------------------------------------------------------------------------------------
# Logger callbacks


class LogCollector:
    """An fmi2CallbackFunctions struct whose logger appends (status, category, message) to
    `self.messages`. fmpy's native logger proxy formats the variadic message first (the FMU
    calls the logger with format "%s")."""

    def __init__(self):
        self.messages: list[tuple[int, str, str]] = []

        def _log(env, instance_name, status, category, message):
            self.messages.append(
                (
                    int(status),
                    category.decode("utf-8", "replace") if category else "",
                    message.decode("utf-8", "replace") if message else "",
                )
            )

        self._fn = fmi2CallbackLoggerTYPE(_log)  # keep a reference (GC!)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._fn
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(self.callbacks))

    def clear(self):
        self.messages.clear()

    def with_status(self, status: int) -> list[tuple[int, str, str]]:
        return [m for m in self.messages if m[0] == status]

    def text(self) -> str:
        return "\n".join(f"[{s}] {c}: {m}" for s, c, m in self.messages)


# --------------------------------------------------------------------------------------------
# Instances and raw calls


def slave(unzipdir, md=None, name="inst", logger: LogCollector | None = None,
          logging_on=False) -> FMU2Slave:
    """Load and instantiate a co-simulation instance of the extracted FMU."""
    md = md or read_model_description(Path(unzipdir, "modelDescription.xml"))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=str(unzipdir),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    fmu.instantiate(callbacks=logger.callbacks if logger else None, loggingOn=logging_on)
    return fmu


def status(fn, *args, **kwargs) -> int:
    """Call an fmpy method; return 0/1 on success and the fmi2Status of an FMICallException."""
    try:
        r = fn(*args, **kwargs)
    except FMICallException as e:
        return e.status
    return r if isinstance(r, int) else OK


def raw(fmu: FMU2Slave, fname: str, *args) -> int:
    """Call the ctypes function fmpy loaded from the FMU's library, without fmpy's status check
    (returns the raw fmi2Status)."""
    return fmu._functions[fname](*args)


def do_step(fmu: FMU2Slave, t: float, h: float) -> int:
    return raw(fmu, "fmi2DoStep", fmu.component, t, h, 1)


def init(fmu: FMU2Slave, start=0.0, stop=None, params: dict | None = None, vrs=None):
    fmu.setupExperiment(startTime=start, stopTime=stop)
    if params:
        fmu.setReal([vrs[k] for k in params], list(params.values()))
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def variables(md):
    return {v.name: v for v in md.modelVariables}


def vr_map(md) -> dict[str, int]:
    return {v.name: v.valueReference for v in md.modelVariables}


def real_outputs(md):
    return [v for v in md.modelVariables if v.causality == "output" and v.type == "Real"]


# --------------------------------------------------------------------------------------------
# Subprocess runner


RESULT_TAG = "@@RESULT@@ "


def emit(**kv):
    """Used inside snippets: report values to the parent test."""
    print(RESULT_TAG + json.dumps(kv), flush=True)


class SnippetResult:
    def __init__(self, proc: subprocess.CompletedProcess, code: str):
        self.returncode = proc.returncode
        self.stdout = proc.stdout
        self.stderr = proc.stderr
        self.code = code
        self.values: dict = {}
        for line in proc.stdout.splitlines():
            if line.startswith(RESULT_TAG):
                self.values.update(json.loads(line[len(RESULT_TAG):]))

    def __getitem__(self, k):
        return self.values[k]

    def describe(self) -> str:
        rc = self.returncode
        how = f"killed by signal {-rc}" if rc < 0 else f"exit code {rc}"
        return (
            f"snippet {how}\n--- code ---\n{self.code}\n--- stdout ---\n{self.stdout[-4000:]}"
            f"\n--- stderr ---\n{self.stderr[-4000:]}"
        )


def run_snippet(code: str, timeout: float = 120, **params) -> SnippetResult:
    """Run `code` in a fresh Python process with this module star-imported and `params`
    bound as globals (JSON-serialisable values). A crash shows up as a non-zero return code
    here instead of killing pytest."""
    header = (
        "import sys, json\n"
        f"sys.path.insert(0, {str(HERE)!r})\n"
        "from fmu_tools import *\n"
        + "".join(f"{k} = json.loads({json.dumps(json.dumps(v))})\n" for k, v in params.items())
    )
    full = header + textwrap.dedent(code)
    proc = subprocess.run(
        [sys.executable, "-c", full],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=str(REPO),
    )
    return SnippetResult(proc, full)


# --------------------------------------------------------------------------------------------
# Snippet preamble and runner used by the misuse/logging/state/resources tests

PRE = """
md = read_model_description(UNZIP + '/modelDescription.xml')
VR = vr_map(md)
def new(name='inst', logging_on=False):
    log = LogCollector()
    fmu = slave(UNZIP, md, name=name, logger=log, logging_on=logging_on)
    return fmu, log
def setr(fmu, vr, x):
    from fmpy.fmi2 import fmi2ValueReference, fmi2Real
    return raw(fmu, 'fmi2SetReal', fmu.component, (fmi2ValueReference * 1)(vr), 1,
               (fmi2Real * 1)(x))
def getr(fmu, vr):
    from fmpy.fmi2 import fmi2ValueReference, fmi2Real
    out = (fmi2Real * 1)()
    s = raw(fmu, 'fmi2GetReal', fmu.component, (fmi2ValueReference * 1)(vr), 1, out)
    return s, out[0]
def initialized(name='inst', stop=None):
    fmu, log = new(name)
    init(fmu, stop=stop)
    return fmu, log
"""


def run(fmu, code, **params):
    """Run a snippet (after PRE) against the extracted FMU `fmu`; it must exit cleanly and
    emit done=1."""
    r = run_snippet(PRE + code, UNZIP=str(fmu.unzipdir), **params)
    assert r.returncode == 0, r.describe()
    assert "done" in r.values, "snippet did not finish\n" + r.describe()
    return r


def pick(md, pred):
    return next((v for v in md.modelVariables if pred(v)), None)


def assert_logged(r, key, *words):
    msgs = r[key]
    assert any(all(w in m[2] for w in words) and m[0] == ERROR for m in msgs), (
        f"no error message containing {words} in {key}: {msgs}"
    )


