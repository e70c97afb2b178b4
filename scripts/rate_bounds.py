#!/usr/bin/env python3
"""One-sided lower confidence bounds (Clopper-Pearson) of success rates from counts.

    python3 scripts/rate_bounds.py 70/70 13/15 [--confidence 0.95]

A sweep's table gives counts (k of n sets ranked the hidden cause first, ...). The issue's
criteria are rates ("at least 90 % of the sets"): this prints, for each k/n, the rate and the
rate it is at least, at the given confidence, so a row of 2/2 is not read as 100 %.
"""

from __future__ import annotations

import argparse
import math
import sys


def tail(k: int, n: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p), its terms in logarithms (no overflow at large n)."""
    if p <= 0.0:
        return 1.0 if k == 0 else 0.0
    if p >= 1.0:
        return 1.0
    lp, lq = math.log(p), math.log1p(-p)
    lf = math.lgamma(n + 1)
    return sum(math.exp(lf - math.lgamma(i + 1) - math.lgamma(n - i + 1) + i * lp + (n - i) * lq)
               for i in range(k, n + 1))


def lower_bound(k: int, n: int, confidence: float = 0.95) -> float:
    """The smallest rate p with P(X >= k | p) >= 1 - confidence (0 when k = 0)."""
    if k == 0:
        return 0.0
    alpha = 1.0 - confidence
    lo, hi = 0.0, 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if tail(k, n, mid) < alpha:
            lo = mid
        else:
            hi = mid
    return lo


def parse(text: str) -> tuple[int, int]:
    try:
        k, n = (int(x) for x in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not K/N (two whole numbers)")
    if not 0 <= k <= n or n == 0:
        raise argparse.ArgumentTypeError(f"'{text}': need 0 <= K <= N and N > 0")
    return k, n


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("counts", nargs="+", type=parse, metavar="K/N")
    ap.add_argument("--confidence", type=float, default=0.95)
    a = ap.parse_args(argv)
    if not 0.0 < a.confidence < 1.0:
        ap.error("--confidence must lie between 0 and 1")
    for k, n in a.counts:
        print(f"{k}/{n}: rate {100.0 * k / n:.1f} %, at least {100.0 * lower_bound(k, n, a.confidence):.1f} % "
              f"({100.0 * a.confidence:g} % one-sided)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
