"""scripts/rate_bounds.py: the README's lower bounds of the sweep rates."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from fmu_tools import REPO

SCRIPT = REPO / "scripts" / "rate_bounds.py"
spec = importlib.util.spec_from_file_location("rate_bounds", SCRIPT)
rb = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rb)


def test_all_successes_have_the_closed_form_bound():
    # With k = n, P(X >= n) = p^n, so the bound is alpha^(1/n).
    for n in (2, 21, 70):
        assert rb.lower_bound(n, n) == pytest.approx(0.05 ** (1.0 / n), abs=1e-12)
    assert rb.lower_bound(0, 5) == 0.0


def test_a_bound_below_n_leaves_exactly_alpha_in_the_tail():
    p = rb.lower_bound(13, 15)
    assert rb.tail(13, 15, p) == pytest.approx(0.05, abs=1e-9)
    assert 0.63 < p < 0.64
    # More sets at the same rate bound it higher, and thousands of sets do not overflow.
    assert rb.lower_bound(26, 30) > p
    assert 0.89 < rb.lower_bound(1820, 2000) < 0.91


def test_command_line_prints_rates_and_refuses_bad_counts():
    out = subprocess.run([sys.executable, str(SCRIPT), "2/2", "70/70"], capture_output=True, text=True,
                         check=True).stdout
    assert "2/2: rate 100.0 %, at least 22.4 %" in out
    assert "70/70: rate 100.0 %, at least 95.8 %" in out
    bad = subprocess.run([sys.executable, str(SCRIPT), "3/2"], capture_output=True, text=True)
    assert bad.returncode != 0 and "'3/2': need 0 <= K <= N" in bad.stderr
