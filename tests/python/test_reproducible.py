"""Same sources give the same archive bytes: packaging the same library twice (at different
times, from a copy with another path and mtime, into different folders) gives identical FMUs."""

import os
import shutil
import subprocess
import time
import zipfile

import pytest

from fmu_tools import DIST, REPO, dist_fmus, target_dir


@pytest.fixture(scope="module")
def built():
    tdir = target_dir()
    exe, lib = tdir / "release" / "hevfmu", tdir / "release" / "libhevfmu.so"
    if not (exe.is_file() and lib.is_file()):
        proc = subprocess.run(["bash", "packaging/build.sh"], cwd=REPO, capture_output=True,
                              text=True)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert exe.is_file() and lib.is_file(), f"no release build in {tdir}"
    return exe, lib


def package(exe, lib, out):
    proc = subprocess.run([str(exe), "package", "--lib", str(lib), "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return sorted(out.glob("*.fmu"))


def test_packaging_twice_gives_identical_bytes(built, tmp_path):
    exe, lib = built
    first = package(exe, lib, tmp_path / "a")
    assert first, "the packager wrote no FMU"
    time.sleep(1.1)  # a timestamp taken from the clock would now differ
    lib_copy = tmp_path / "elsewhere" / "libhevfmu.so"
    lib_copy.parent.mkdir()
    shutil.copyfile(lib, lib_copy)
    os.utime(lib_copy, (1_000_000_000, 1_000_000_000))
    second = package(exe, lib_copy, tmp_path / "b" / "deeper")
    assert [p.name for p in first] == [p.name for p in second]
    for a, b in zip(first, second):
        assert a.read_bytes() == b.read_bytes(), f"{a.name} differs between two packagings"


def test_archive_entries_are_normalised(built, tmp_path):
    exe, lib = built
    for path in package(exe, lib, tmp_path / "n"):
        with zipfile.ZipFile(path) as z:
            infos = z.infolist()
            names = [i.filename for i in infos]
            assert names == sorted(names), f"{path.name}: entries not sorted"
            assert len({i.date_time for i in infos}) == 1, f"{path.name}: varying timestamps"
            assert {(i.external_attr >> 16) & 0o777 for i in infos} == {0o644}
            assert "modelDescription.xml" in names and "resources/manifest.json" in names


def test_packager_writes_every_model_and_dist_is_current(built, tmp_path):
    exe, lib = built
    proc = subprocess.run([str(exe), "models"], capture_output=True, text=True, check=True)
    models = sorted(line.split()[0] for line in proc.stdout.splitlines() if line.strip())
    packaged = package(exe, lib, tmp_path / "m")
    assert [p.stem for p in packaged] == models
    # dist/ holds every model; where its library is this build's, it is byte-identical
    assert sorted(p.stem for p in dist_fmus()) == models, f"{DIST} is missing models"
    lib_bytes = lib.read_bytes()
    fresh = {p.name: p.read_bytes() for p in packaged}
    for d in dist_fmus():
        with zipfile.ZipFile(d) as z:
            so = [n for n in z.namelist() if n.startswith("binaries/linux64/")]
            same_lib = len(so) == 1 and z.read(so[0]) == lib_bytes
        if same_lib:
            assert d.read_bytes() == fresh[d.name], f"{d} differs from a fresh packaging"
