"""resources/manifest.json guards the resources folder: a missing or corrupt folder makes
fmi2Instantiate return NULL (fmpy raises) with a logged reason. fmuResourceLocation URIs with
spaces and other percent-encoded characters work."""

import json
import shutil
from types import SimpleNamespace

import fmpy
import pytest

from fmu_tools import run

INSTANTIATE = """
log = LogCollector()
try:
    fmu = slave(UNZIP, md, logger=log)
    ok = True
    init(fmu)
    s = do_step(fmu, 0.0, 0.1)
except Exception as e:
    ok, s = False, repr(e)
emit(ok=ok, step=s, log=log.messages, uri=pathlib.Path(UNZIP, 'resources').as_uri(), done=1)
"""


def instantiate_in(unzipdir):
    return run(SimpleNamespace(unzipdir=unzipdir), "import pathlib\n" + INSTANTIATE)


@pytest.fixture
def fresh_copy(fmu, tmp_path):
    """A private extraction of the FMU that the test may damage."""
    d = tmp_path / "fmu"
    fmpy.extract(str(fmu.path), str(d))
    return d


def manifest(d):
    return json.loads((d / "resources" / "manifest.json").read_text())


def refused(r, *words):
    assert r["ok"] is False, f"instantiate succeeded (doStep -> {r['step']}); log {r['log']}"
    assert any(m[0] == 3 and all(w in m[2] for w in words) for m in r["log"]), (
        f"no error message with {words}: {r['log']}"
    )


def test_intact_copy_instantiates(fresh_copy):
    r = instantiate_in(fresh_copy)
    assert r["ok"] is True and r["step"] == 0, r.values


def test_missing_manifest(fresh_copy):
    (fresh_copy / "resources" / "manifest.json").unlink()
    refused(instantiate_in(fresh_copy), "fmi2Instantiate", "manifest.json")


def test_missing_resources_folder(fresh_copy):
    shutil.rmtree(fresh_copy / "resources")
    refused(instantiate_in(fresh_copy), "fmi2Instantiate", "resources")


def test_corrupt_resource_file(fresh_copy):
    files = manifest(fresh_copy)["files"]
    if files:
        name = sorted(files)[0]
        p = fresh_copy / "resources" / name
        data = bytearray(p.read_bytes())
        if data:
            data[len(data) // 2] ^= 0x20
        else:
            data = bytearray(b"x")
        p.write_bytes(bytes(data))
        refused(instantiate_in(fresh_copy), "fmi2Instantiate", name, "corrupt")
    else:
        # no resource file besides the manifest: corrupt the manifest itself
        p = fresh_copy / "resources" / "manifest.json"
        p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2])
        refused(instantiate_in(fresh_copy), "fmi2Instantiate", "corrupt manifest")


def test_missing_resource_file(fresh_copy):
    files = manifest(fresh_copy)["files"]
    if not files:
        pytest.skip("this FMU ships no resource file besides the manifest")
    name = sorted(files)[-1]
    (fresh_copy / "resources" / name).unlink()
    refused(instantiate_in(fresh_copy), "fmi2Instantiate", name, "missing")


def test_manifest_of_another_model_or_guid(fresh_copy):
    p = fresh_copy / "resources" / "manifest.json"
    m = json.loads(p.read_text())
    m["guid"] = "{00000000-1111-2222-3333-444444444444}"
    p.write_text(json.dumps(m))
    refused(instantiate_in(fresh_copy), "fmi2Instantiate", "belong")


def test_manifest_listing_a_file_that_is_not_there(fresh_copy):
    p = fresh_copy / "resources" / "manifest.json"
    m = json.loads(p.read_text())
    m["files"]["ghost.csv"] = "0" * 64
    p.write_text(json.dumps(m))
    refused(instantiate_in(fresh_copy), "fmi2Instantiate", "ghost.csv")


@pytest.mark.parametrize(
    "dirname",
    ["with spaces", "hash#and%percent", "unicod\u00e9 \u00fc\u00df", "semi;colon&amp=q?x"],
)
def test_instantiate_from_a_path_that_needs_percent_encoding(fmu, tmp_path, dirname):
    d = tmp_path / dirname / "My FMU"
    fmpy.extract(str(fmu.path), str(d))
    r = instantiate_in(d)
    assert "%" in r["uri"] or dirname.isascii(), r["uri"]
    assert r["ok"] is True, f"instantiate failed for {r['uri']}: {r['step']} {r['log']}"
    assert r["step"] == 0
