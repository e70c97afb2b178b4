"""The compare report renders in a real browser: headless Chromium screenshots it, and the
picture has the plots in it (not a blank or broken page)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile

import numpy as np
import pytest
from matplotlib import image

from fmu_tools import DIST, REPO, target_dir

EXE = target_dir() / "release" / "hevfmu"
EXAMPLE = REPO / "data" / "examples" / "vehicle_body_udds600.csv"


def test_compare_report_renders_in_headless_chromium(tmp_path):
    browser = shutil.which("chromium")
    assert browser, "chromium is installed by scripts/setup.sh"
    out = tmp_path / "cmp"
    subprocess.run([str(EXE), "compare", "--fmu", str(DIST / "VehicleBody.fmu"), "--measurements", str(EXAMPLE),
                    "--out", str(out), "--quiet"], check=True, cwd=REPO, capture_output=True)
    html = out / "report.html"
    text = html.read_text()
    assert "<svg" in text and "speed" in text
    # Self-contained: nothing is fetched from anywhere.
    assert 'src="http' not in text and 'href="http' not in text and "<script src" not in text
    png = REPO / "out" / "report_screenshot.png"
    png.parent.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                        "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic",
                        f"--user-data-dir={profile}", f"--screenshot={png}", "--window-size=1200,1600",
                        html.as_uri()], check=True, capture_output=True, timeout=120)
    img = image.imread(str(png))
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    rgb = img[..., :3]
    non_white = np.mean(np.any(rgb < 0.9, axis=-1))
    assert non_white > 0.02, f"the page is (nearly) blank: {non_white:.3%} non-white pixels"
    # Plot lines are drawn in colour: some pixels are far from grey.
    colourful = np.mean(np.ptp(rgb, axis=-1) > 0.3)
    assert colourful > 0.001, "no coloured plot lines rendered"
