#!/usr/bin/env python3
"""Groups of runs (for example the seeds of one step, of its halving, of another
setting), compared on the study's three measures by the scatter of their run means
rather than by each run's blocking error. Reads each run's summary.json; standard
library only.

The scatter of a single run about its group's mean is taken to be the same in every
group (runs of one model at nearby settings), and pooled over the groups: s_p, on
Σ (nᵢ − 1) degrees of freedom (a group of one run adds none, but is compared). For
each measure the script prints each group's mean of its run means, s_p and how many
blocking errors it is (s_p over the root mean square of all the runs' blocking errors:
1 where those errors are right), and for the first group against each other one the
difference of the means, relative and as Student's t = (x̄₁ − x̄ⱼ) / (s_p √(1/n₁ +
1/nⱼ)), with its two-sided p value and the 95 % interval of the difference.

    python3 groups.py A1 A2 [A3 ...] -- B1 [B2 ...] [-- C1 ...]
    python3 groups.py --check    # the t distribution against tabulated values
"""
import math
import statistics
import sys

from distances import MEASURES, summary


def t_density(x, nu):
    log_c = math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2) - 0.5 * math.log(nu * math.pi)
    return math.exp(log_c - (nu + 1) / 2 * math.log1p(x * x / nu))


def t_central(t, nu, intervals=4000):
    """P(|T| ≤ t) for Student's T on nu degrees of freedom, by Simpson's rule on [0, t]
    (the density is smooth; 4000 intervals hold it to far below the digits printed)."""
    t = abs(t)
    h = t / intervals
    s = t_density(0.0, nu) + t_density(t, nu)
    s += sum((4 if i % 2 else 2) * t_density(i * h, nu) for i in range(1, intervals))
    return 2 * s * h / 3


def t_quantile_95(nu):
    """The t with P(|T| ≤ t) = 0.95, by bisection."""
    lo, hi = 0.0, 100.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if t_central(mid, nu, 400) < 0.95 else (lo, mid)
    return 0.5 * (lo + hi)


def difference(d, se, ref, nu, q=None):
    """A difference d of means with standard error se, relative to ref: the percentage,
    its 95 % interval, Student's t on nu degrees of freedom and the two-sided p (q, the
    95 % point, where the caller has it)."""
    q = t_quantile_95(nu) if q is None else q
    t = d / se
    return (
        f"{100 * d / ref:+.2f} % (95 % interval {100 * (d - q * se) / ref:+.2f} to "
        f"{100 * (d + q * se) / ref:+.2f} %), t {t:+.2f}, p {1 - t_central(t, nu):.3f}"
    )


def load(runs):
    return [summary(r) for r in runs]


def check():
    """Student's t against tabulated values: the two-sided 95 % points on 3, 5, 10 and
    30 degrees of freedom (3.1824, 2.5706, 2.2281, 2.0423), P(|T| > 2) = 0.0734 on 10,
    and P(|T| > 1) = 0.5 on 1 (the Cauchy distribution)."""
    for nu, ref in [(3, 3.1824), (5, 2.5706), (10, 2.2281), (30, 2.0423)]:
        assert abs(t_quantile_95(nu) - ref) < 1e-4, (nu, t_quantile_95(nu), ref)
    assert abs(1 - t_central(2.0, 10) - 0.0734) < 1e-4
    assert abs(1 - t_central(1.0, 1) - 0.5) < 1e-9
    print("t distribution: ok")


def main(args):
    if args == ["--check"]:
        return check()
    groups, current = [], []
    for a in args + ["--"]:
        if a == "--":
            groups.append(current)
            current = []
        else:
            current.append(a)
    if len(groups) < 2 or not all(groups) or sum(len(g) - 1 for g in groups) < 1:
        sys.exit(__doc__)
    summaries = [load(g) for g in groups]
    nu = sum(len(g) - 1 for g in groups)
    q = t_quantile_95(nu)
    print(
        "groups of " + ", ".join(str(len(g)) for g in groups) + " runs; "
        f"a run's scatter pooled over {nu} degrees of freedom"
    )
    for key, name in MEASURES:
        means = [[s[key]["mean"] for s in g] for g in summaries]
        errs = [s[key]["stderr"] for g in summaries for s in g]
        centres = [statistics.mean(m) for m in means]
        ss = sum(sum((x - c) ** 2 for x in m) for m, c in zip(means, centres))
        sp = math.sqrt(ss / nu)
        rms = math.sqrt(sum(e * e for e in errs) / len(errs))
        print(
            f"{name}: means {', '.join(f'{c:.6g}' for c in centres)}; "
            f"a run's scatter {sp:.3g} = {sp / rms:.2f} blocking errors"
        )
        n1, m1 = len(means[0]), centres[0]
        for j in range(1, len(means)):
            nj, mj = len(means[j]), centres[j]
            se = sp * math.sqrt(1 / n1 + 1 / nj)
            print(f"  1 against {j + 1}: {difference(m1 - mj, se, mj, nu, q)}")


if __name__ == "__main__":
    main(sys.argv[1:])
