#!/usr/bin/python3
"""Minimax polynomials for include/dcoupling/core/sin_cos.hpp, by the Remez exchange (mpmath).

With z = r^2 and |r| <= R (R a little above pi/4, the reduced range plus its rounding):
  sin r = r + r^3 P(z),        P of degree --sin-degree (default 5: terms to r^13),
  cos r = 1 - z/2 + z^2 Q(z),  Q of degree --cos-degree (default 5: terms to r^14),
each fitted for the least maximum RELATIVE error of sin r and cos r, i.e. P against
(sin r - r)/r^3 with weight r^3/sin r, Q against (cos r - 1 + z/2)/z^2 with weight z^2/cos r.
Prints the coefficients rounded to double as C hex-float literals, lowest degree first, and
the maximum relative error of the rounded polynomials (exact arithmetic) in units of 2^-53.

  /usr/bin/python3 scripts/fit_sin_cos_polynomials.py [--sin-degree N] [--cos-degree N]
"""
import argparse
import sys

import mpmath as mp

mp.mp.dps = 30
R = mp.mpf("0.78539817")  # pi/4 = 0.785398163...; the reduction gives |r| <= pi/4 (1 + 2^-40)
Z_MAX = R * R


def sin_target(z):
    """(sin r - r) / r^3 = sum_{k>=1} (-1)^k z^(k-1) / (2k+1)!, by its series (no cancellation;
    29 terms: the rest is below 1e-60 for z < 0.62)."""
    return mp.fsum((-1) ** k * z ** (k - 1) / mp.factorial(2 * k + 1) for k in range(1, 30))


def cos_target(z):
    """(cos r - 1 + z/2) / z^2 = sum_{k>=2} (-1)^k z^(k-2) / (2k)!."""
    return mp.fsum((-1) ** k * z ** (k - 2) / mp.factorial(2 * k) for k in range(2, 30))


def sin_weight(z):
    r = mp.sqrt(z)
    return r ** 3 / mp.sin(r) if z > 0 else mp.mpf(0)


def cos_weight(z):
    return z * z / mp.cos(mp.sqrt(z))


def poly(c, z):
    return mp.polyval(list(reversed(c)), z)


def weighted_error(c, f, w, z):
    return (poly(c, z) - f(z)) * w(z)


def refine(c, f, w, lo, hi):
    """The z in [lo, hi] where |weighted error| peaks (golden section; one peak in the bracket)."""
    g = lambda z: abs(weighted_error(c, f, w, z))
    ratio = (mp.sqrt(5) - 1) / 2
    a, b = lo, hi
    for _ in range(60):
        z1, z2 = b - ratio * (b - a), a + ratio * (b - a)
        if g(z1) > g(z2):
            b = z2
        else:
            a = z1
    return (a + b) / 2


def extrema(c, f, w, count):
    """The count alternating extrema of the weighted error on [0, Z_MAX]: local peaks of
    |error| on a grid, refined, and the ends (the weight vanishes at 0: its first grid point)."""
    steps = 2000
    grid = [Z_MAX * mp.mpf(i) / steps for i in range(steps + 1)]
    e = [abs(weighted_error(c, f, w, z)) for z in grid]
    candidates = []
    for i in range(1, steps + 1):
        if i == 1 or i == steps:  # the ends, whatever their size (a start far from alternating)
            candidates.append(grid[i])
        elif e[i] >= e[i - 1] and e[i] >= e[i + 1]:
            candidates.append(refine(c, f, w, grid[i - 1], grid[i + 1]))
    # Keep the largest of each run of equal sign, then drop the smaller end until count remain.
    points = []
    for z in candidates:
        v = weighted_error(c, f, w, z)
        if points and mp.sign(v) == mp.sign(points[-1][1]):
            if abs(v) > abs(points[-1][1]):
                points[-1] = (z, v)
        else:
            points.append((z, v))
    while len(points) > count:
        points.pop(0 if abs(points[0][1]) < abs(points[-1][1]) else -1)
    return [z for z, _ in points], max(abs(v) for _, v in points)


def remez(f, w, degree, iterations=30):
    n = degree + 1
    # Start from Chebyshev points of (0, Z_MAX] (the weight vanishes at 0).
    ref = [Z_MAX * (1 - mp.cos(mp.pi * (i + 0.5) / (n + 1))) / 2 for i in range(n + 1)]
    ref[-1] = Z_MAX
    best = None
    for _ in range(iterations):
        A = mp.matrix(n + 1, n + 1)
        b = mp.matrix(n + 1, 1)
        for i, z in enumerate(ref):
            for j in range(n):
                A[i, j] = z ** j
            A[i, n] = (-1) ** i / w(z)
            b[i] = f(z)
        sol = mp.lu_solve(A, b)
        c = [sol[j] for j in range(n)]
        level = abs(sol[n])
        ref, peak = extrema(c, f, w, n + 1)
        best = c
        if len(ref) < n + 1:
            break
        print(f"  remez: level {mp.nstr(level, 5)}, peak {mp.nstr(peak, 5)}", file=sys.stderr)
        if peak - level < level * mp.mpf("1e-6"):
            break
    return best, level


def to_double(x):
    return float(x)  # round to nearest


def max_error(c, f, w):
    """max |weighted error| over 10^4 points of (0, Z_MAX]."""
    return max(abs(weighted_error(c, f, w, Z_MAX * mp.mpf(i) / 10000)) for i in range(1, 10001))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sin-degree", type=int, default=5)
    parser.add_argument("--cos-degree", type=int, default=5)
    args = parser.parse_args()
    ulp = mp.mpf(2) ** -53
    for name, f, w, degree, first in (("sin", sin_target, sin_weight, args.sin_degree, 3),
                                      ("cos", cos_target, cos_weight, args.cos_degree, 4)):
        c, level = remez(f, w, degree)
        cd = [mp.mpf(to_double(v)) for v in c]
        exact, err = max_error(c, f, w), max_error(cd, f, w)
        print(f"// {name}: degree {degree} in z (r^{first + 2 * degree}); max relative error "
              f"{mp.nstr(exact, 3)} (Remez level {mp.nstr(level, 3)}), coefficients rounded to double "
              f"{mp.nstr(err, 3)} = {mp.nstr(err / ulp, 3)} x 2^-53")
        for j, v in enumerate(cd):
            print(f"  {float(v).hex()},  // r^{first + 2 * j}")


if __name__ == "__main__":
    main()
