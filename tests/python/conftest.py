"""pytest configuration of the Python FMU tests.

Every test that takes the `fmu` fixture runs once per `dist/*.fmu`. When dist/ holds no FMU,
`bash packaging/build.sh` is run once; if there is still none, those tests fail (they are not
skipped) so an empty dist/ can never look like a green suite.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fmpy  # noqa: E402
from fmpy.model_description import ModelDescription, read_model_description  # noqa: E402

from fmu_tools import DIST, REPO, dist_fmus  # noqa: E402

_BUILD_LOG: str | None = None


def _ensure_dist() -> list[Path]:
    global _BUILD_LOG
    fmus = dist_fmus()
    if fmus or _BUILD_LOG is not None:
        return fmus
    proc = subprocess.run(
        ["bash", "packaging/build.sh"], cwd=REPO, capture_output=True, text=True
    )
    _BUILD_LOG = f"exit code {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return dist_fmus()


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: longer simulations")


def pytest_generate_tests(metafunc):
    if "fmu_path" in metafunc.fixturenames:
        fmus = _ensure_dist()
        if fmus:
            metafunc.parametrize("fmu_path", fmus, ids=[p.stem for p in fmus], scope="session")
        else:
            metafunc.parametrize("fmu_path", [None], ids=["NO-FMU-IN-DIST"], scope="session")


@dataclass
class FmuUnderTest:
    path: Path
    md: ModelDescription
    unzipdir: Path

    @property
    def name(self) -> str:
        return self.md.modelName


_EXTRACTED: dict[Path, FmuUnderTest] = {}


def _extract(path: Path, root: Path) -> FmuUnderTest:
    if path not in _EXTRACTED:
        unzipdir = root / path.stem
        if unzipdir.exists():
            shutil.rmtree(unzipdir)
        fmpy.extract(str(path), str(unzipdir))
        md = read_model_description(str(path))
        _EXTRACTED[path] = FmuUnderTest(path, md, unzipdir)
    return _EXTRACTED[path]


@pytest.fixture(scope="session")
def extract_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("extracted")


@pytest.fixture(scope="session")
def fmu(fmu_path, extract_root) -> FmuUnderTest:
    """One FMU of dist/, extracted once per session (tests must not modify the folder)."""
    if fmu_path is None:
        pytest.fail(
            f"no FMU in {DIST}: packaging/build.sh did not produce any\n{_BUILD_LOG or ''}",
            pytrace=False,
        )
    return _extract(fmu_path, extract_root)


@pytest.fixture(scope="session")
def model_fmu(extract_root):
    """model_fmu("VehicleBody") -> the extracted dist/VehicleBody.fmu (fails if absent)."""

    def get(name: str) -> FmuUnderTest:
        fmus = {p.stem: p for p in _ensure_dist()}
        if name not in fmus:
            pytest.fail(
                f"dist/{name}.fmu is missing (dist holds {sorted(fmus)})\n{_BUILD_LOG or ''}",
                pytrace=False,
            )
        return _extract(fmus[name], extract_root)

    return get


@pytest.fixture(scope="session")
def vehicle_body(model_fmu) -> FmuUnderTest:
    return model_fmu("VehicleBody")
