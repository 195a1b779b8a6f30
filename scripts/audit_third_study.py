#!/usr/bin/env python
"""Independent recomputation of the deciding (third) confirmatory study, from its raw logs.

Written for an audit by a reviewer who read the documentation and the plan only:
  docs/third-study-plan.md, docs/third-study.md (its base, tuning and calibration now on
  docs/third-study-base.md), docs/method.md, docs/confirmatory.md, docs/second-study.md,
  data/confirmatory_third/preregistration.yaml.
Nothing is imported or copied from the package (`replication`): its own signed-rank law, spending
boundaries (by numerical integration, and by scipy's normal law as a cross-check), endpoints from the
raw logs, sequential rule and tests. The raw log format (columns, outcome coding, compact encoding,
xz) was read off replication/experiments/runs.py and the manifests' own "log_columns".

Usage:  python scripts/audit_third_study.py [--data DIR] [--no-validate] [--out DIR] [--check]

--check exits 1 when anything differs from the package's exports (rows, values beyond 1e-8 relative,
decisions), a manifest does not match the plan or a log is malformed; the summary lists each.

Sections printed:
  A. the nominal one-sided thresholds of the looks (Lan-DeMets O'Brien-Fleming spending)
  B. the deciding study: run completeness per look, the sequential reading of each complete look,
     the estimates and secondaries at the stopping look, the per-seed table, the diffs against the
     package's exports data/tables/confirmatory_third_endpoints.csv and, once a look is complete,
     confirmatory_third_looks.csv (each look's p-values and decisions)
  C. validations on committed data: base pilot endpoints, second study endpoints and tests,
     the third round's calibration / held-out numbers, synthetic sequential studies, and section B
     end to end on a fake tree with two planted discrepancies, which it must find

READINGS OF THE DOCS (ambiguities resolved here; each also in the audit report):
  R1 late window = episodes > 0.9*H (the last 10%: 4,501-5,000 of 5,000); first half = episodes
     1..H/2 (the plan: "episodes 1-2,500"), warm-up episodes included.
  R2 greedy late success = Case-1 share of the evaluation rows whose 'episodes' >= 0.9*H ("10
     evaluations of 10 held-out targets from episode 4,500": evaluations at 4,500 ... 4,950).
  R3 collapse = the best 500-episode window's Case-1 share minus the last window's (episodes
     4,501-5,000) > 0.2, windows rolling (every 500 consecutive episodes), compared in counts
     (> 100 of 500) so that a drop of exactly 0.2 is not a collapse. The docs do not say rolling or
     consecutive blocks (their window tables use blocks ending at 500, 1,000, ...): rolling is what
     the second study's export and the third round's held-out objective (-0.049) match; blocks
     differ on 14 of the second study's 168 runs. The block variant is kept as collapsed_blocks.
  R4 late_distance_variance = population variance (ddof 0) of final_distance over the late window
     (method.md says only "variance"; ddof 0 is what the base pilot's export matches).
  R5 episodes to a rolling 50% share (validation only): first episode whose trailing 100-episode
     window (full windows only) holds >= 50 Case-1 episodes; the horizon when never.
  R6 signed-rank tests: d rounded to 9 decimals; for the equivalence tests the shifted d +- margin
     rounded to 9 decimals again; zeros dropped; then, up to 50 nonzero differences, the exact null
     law of that many untied ranks applied to the mid-rank statistic (scipy.stats.wilcoxon with
     method="exact" on the nonzero d), ties or not: the plan names the package's look_decisions for
     its "exact law ... approximate where the remaining differences tie". The helper's first reading
     (the normal law where the remaining d tie) is kept as rule "ties-normal", scipy's default
     ('auto': a zero switches it away from the exact law) as rule "scipy"; both printed beside.
  R7 "rejects" = p <= the look's nominal threshold (the plan's "reach the threshold").
  R8 at a look an open primary is decided in the plan's order: superior, else inferior, else
     equivalent, else open (a case where superiority and equivalence both reject is flagged).
  R9 positive control: d = TD3(comparison) - TD3(positive_control) on the same seed, margins of the
     comparison, same looks and thresholds, decisions sticky as for the primaries; detected iff its
     late share is decided superior. Its first-half share is read the same way but does not enter
     the stopping rule.
  R10 secondaries (read once at the stopping look): two-sided signed-rank test (R6 rule) at alpha
     0.025 (the plan's alpha), McNemar's exact (binomial) test for the collapse rate, Benjamini-
     Hochberg over the five; TOST = two one-sided paired t-tests against +-margin (the earlier
     plans' TOST; the third plan does not say which TOST).
  R12 a relative change of a mean (the Fig. 9 readings) is "inconclusive" when TD3's per-seed values
     cross zero (method.md: "a relative change whose reference values cross zero is inconclusive").
  R13 the looks' thresholds are those of the planned information fractions (14/28, 21/28, 1), not
     of the nonzero differences left after dropping zeros.
  R11 BCa intervals use this script's own bootstrap stream (10,000 resamples, seed 0): they cannot
     match the package's to the last digit; they are descriptive.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from itertools import product
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from scipy import optimize, stats

ROUND = 9
ARMS = {"comparison": ("atrtd3", "td3"), "positive_control": ("td3",)}
PRIMARIES = ("late_success", "early_success")
SECONDARIES = ("greedy_success", "collapsed", "late_final_distance", "late_score", "late_distance_variance")
LOWER_IS_BETTER = {
    "collapsed",
    "late_final_distance",
    "late_distance_variance",
    "episodes_to_50",
    "restricted_episodes_to_50",
}
DOC_THRESHOLDS = (0.00041, 0.0038, 0.011)
EXPORTED = PRIMARIES + SECONDARIES
"""The per-run endpoints notebook 13 exports for the deciding study, which this script diffs."""
FAILURES: list[str] = []
"""What --check fails on: rows or values that differ from the package's exports, manifest checks, log problems."""


def hr(title: str, char: str = "=") -> None:
    print()
    print(char * 100)
    print(title)
    print(char * 100)


def fmt(x, digits=4):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return str(bool(x))
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    ax = abs(x)
    if ax != 0 and (ax < 1e-3 or ax >= 1e5):
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}" if ax >= 1 else f"{x:.{digits}f}"


# ----------------------------------------------------------------------------------------------
# raw logs
# ----------------------------------------------------------------------------------------------


def _csv(directory: Path, stem: str) -> Path | None:
    for suffix in (".csv.xz", ".csv", ".csv.gz"):
        p = directory / f"{stem}{suffix}"
        if p.exists():
            return p
    return None


def load_run(directory: Path, algorithm: str) -> dict | None:
    """One run: its manifest, episode log and evaluation log; None when no manifest."""
    mpath = directory / f"{algorithm}.manifest.json"
    if not mpath.exists():
        return None
    manifest = json.loads(mpath.read_text())
    run = {"manifest": manifest, "status": manifest.get("status"), "dir": directory, "algorithm": algorithm}
    if run["status"] != "complete":
        return run
    lp, ep = _csv(directory, algorithm), _csv(directory, f"{algorithm}.eval")
    if lp is None:
        run["status"] = "complete-but-no-log"
        return run
    run["log"] = pd.read_csv(lp)  # pandas decompresses .xz by suffix
    run["eval"] = pd.read_csv(ep) if ep is not None else None
    return run


# ----------------------------------------------------------------------------------------------
# endpoints (per run)
# ----------------------------------------------------------------------------------------------


def endpoints(run: dict) -> dict:
    log = run["log"]
    horizon = int(run["manifest"].get("config", {}).get("episodes", len(log)))
    ep = log["episode"].to_numpy()
    problems = []
    if len(log) != horizon or not np.array_equal(ep, np.arange(1, horizon + 1)):
        problems.append(f"log has {len(log)} rows / episodes not 1..{horizon}")
    succ = (log["outcome"].to_numpy() == 1).astype(int)  # outcome 1 = Case 1, reached and stopped
    if "success" in log.columns and not np.array_equal(succ, log["success"].astype(int).to_numpy()):
        problems.append("success column disagrees with outcome == 1")
    late_start = horizon - horizon // 10  # R1: episodes > 4500 of 5000
    late = ep > late_start
    half = ep <= horizon // 2
    out = {"horizon": horizon, "problems": problems}
    out["late_success"] = succ[late].mean()
    out["early_success"] = succ[half].mean()
    fd = log["final_distance"].to_numpy(float)[late]
    out["late_final_distance"] = fd.mean()
    out["late_distance_variance"] = fd.var(ddof=0)  # R4
    out["late_score"] = log["average_score"].to_numpy(float)[late].mean()
    # R3: block windows of 500 (counts, exact)
    w = 500
    nblk = horizon // w
    blocks = succ[: nblk * w].reshape(nblk, w).sum(axis=1)
    out["window_shares"] = blocks / w
    cs = np.concatenate([[0], np.cumsum(succ)])
    rolling = cs[w:] - cs[:-w]  # every 500-episode window, ending at episode 500 ... H
    out["collapsed"] = int(rolling.max() - rolling[-1] > 0.2 * w)  # R3 (rolling windows)
    out["collapsed_blocks"] = int(blocks.max() - blocks[-1] > 0.2 * w)  # the block-window variant
    # R5 episodes to a rolling 50% share
    r100 = cs[100:] - cs[:-100]  # window ending at episode 100, 101, ...
    hit = np.nonzero(r100 >= 50)[0]
    out["episodes_to_50"] = int(hit[0] + 100) if len(hit) else horizon
    out["reached_50"] = bool(len(hit))
    ev = run.get("eval")
    if ev is not None and len(ev):
        g = ev[ev["episodes"] >= late_start]  # R2
        out["greedy_success"] = (g["outcome"].to_numpy() == 1).mean() if len(g) else float("nan")
        out["greedy_evaluations"] = g["episodes"].nunique()
    else:
        out["greedy_success"] = float("nan")
        out["greedy_evaluations"] = 0
    return out


# ----------------------------------------------------------------------------------------------
# signed-rank tests (own implementation), cross-checked against scipy in the validation
# ----------------------------------------------------------------------------------------------

_EXACT_CACHE: dict[int, np.ndarray] = {}


def exact_counts(n: int) -> np.ndarray:
    """Number of sign patterns of ranks 1..n giving each W+ = 0..n(n+1)/2 (exact, int)."""
    if n not in _EXACT_CACHE:
        c = np.zeros(n * (n + 1) // 2 + 1, dtype=object)
        c[0] = 1
        top = 0
        for r in range(1, n + 1):
            new = c.copy()
            new[r : top + r + 1] += c[: top + 1]
            c = new
            top += r
        _EXACT_CACHE[n] = c
    return _EXACT_CACHE[n]


def signed_rank(d, alternative: str, rule: str = "plan") -> dict:
    """Wilcoxon signed-rank test of H0: symmetric about 0. alternative 'greater' | 'less' | 'two-sided'.
    rule 'plan' (R6) or 'scipy' (scipy.stats.wilcoxon's default method='auto', zero_method='wilcox')."""
    d = np.round(np.asarray(d, dtype=float), ROUND)
    n_all = len(d)
    nz = d[d != 0]
    n = len(nz)
    if n == 0:
        return {"p": 1.0, "n": 0, "w": 0.0, "method": "no nonzero differences"}
    a = np.abs(nz)
    ranks = stats.rankdata(a)  # average ranks for ties
    w = float(ranks[nz > 0].sum())
    _, tcounts = np.unique(a, return_counts=True)
    ties = bool((tcounts > 1).any())
    zeros = n < n_all
    if rule == "plan" and n <= 50:
        # The plan names replication.analysis.sequential.look_decisions; its words "the exact signed-rank
        # law (up to 50 seeds) ... approximate where the remaining differences tie" read (main session's
        # reading, after the helper's first draft used the normal law on ties): the exact null law of n
        # untied ranks applied to the mid-rank statistic, i.e. scipy.stats.wilcoxon(method="exact") on the
        # nonzero differences, ties or not.
        p = float(stats.wilcoxon(nz, alternative=alternative, method="exact").pvalue)
        return {"p": p, "n": n, "w": w, "method": "exact (mid-ranks)", "ties": ties, "zeros": n_all - n}
    if rule in ("plan", "ties-normal"):
        method = "exact" if (n <= 50 and not ties) else "normal"
    else:
        if n_all <= 50 and not ties and not zeros:
            method = "exact"
        elif n_all <= 13:
            method = "permutation"
        else:
            method = "normal"
    if method == "exact":
        c = exact_counts(n)
        total = 2**n
        wi = round(w)
        ge = float(sum(c[wi:]) / total)
        le = float(sum(c[: wi + 1]) / total)
    elif method == "permutation":
        # all 2^n sign patterns of the nonzero ranks (zeros contribute nothing)
        sums = np.array([sum(r for r, s in zip(ranks, signs, strict=True) if s) for signs in product((0, 1), repeat=n)])
        tol = 1e-9
        ge = float(np.mean(sums >= w - tol))
        le = float(np.mean(sums <= w + tol))
    else:
        mean = n * (n + 1) / 4
        var = n * (n + 1) * (2 * n + 1) / 24 - float(((tcounts**3) - tcounts).sum()) / 48
        z = (w - mean) / math.sqrt(var)
        ge = float(stats.norm.sf(z))
        le = float(stats.norm.cdf(z))
    if alternative == "greater":
        p = ge
    elif alternative == "less":
        p = le
    else:
        p = min(1.0, 2 * min(ge, le))
    return {"p": p, "n": n, "w": w, "method": method, "ties": ties, "zeros": n_all - n}


def tost_t(d, margin: float) -> float:
    """TOST by two one-sided paired t-tests of mean(d) against -margin and +margin: max of the two p."""
    d = np.asarray(d, float)
    n = len(d)
    m, s = d.mean(), d.std(ddof=1)
    if s == 0:
        return 0.0 if abs(m) < margin else 1.0
    se = s / math.sqrt(n)
    p_low = stats.t.sf((m + margin) / se, n - 1)
    p_high = stats.t.cdf((m - margin) / se, n - 1)
    return float(max(p_low, p_high))


def holm(ps):
    ps = np.asarray(ps, float)
    order = np.argsort(ps)
    k = len(ps)
    adj = np.empty(k)
    run = 0.0
    for i, j in enumerate(order):
        run = max(run, (k - i) * ps[j])
        adj[j] = min(1.0, run)
    return adj


def bh(ps):
    ps = np.asarray(ps, float)
    k = len(ps)
    order = np.argsort(ps)[::-1]
    adj = np.empty(k)
    run = 1.0
    for idx, j in enumerate(order):
        rank = k - idx
        run = min(run, ps[j] * k / rank)
        adj[j] = run
    return adj


def mcnemar_exact(x01, y01) -> dict:
    x01, y01 = np.asarray(x01, int), np.asarray(y01, int)
    b = int(((x01 == 1) & (y01 == 0)).sum())
    c = int(((x01 == 0) & (y01 == 1)).sum())
    if b + c == 0:
        return {"p": 1.0, "b": b, "c": c}
    p = min(1.0, 2 * stats.binom.cdf(min(b, c), b + c, 0.5))
    return {"p": float(p), "b": b, "c": c}


def bca(x, y, stat, resamples=10000, seed=0, level=0.95):
    """Paired BCa interval of stat(x[idx], y[idx]) (own stream, R11)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    theta = stat(x, y)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(resamples, n))
    boots = np.array([stat(x[i], y[i]) for i in idx])
    prop = np.mean(boots < theta) + 0.5 * np.mean(boots == theta)
    prop = min(max(prop, 1 / resamples), 1 - 1 / resamples)
    z0 = stats.norm.ppf(prop)
    jack = np.array([stat(np.delete(x, i), np.delete(y, i)) for i in range(n)])
    jm = jack.mean()
    num, den = ((jm - jack) ** 3).sum(), 6 * (((jm - jack) ** 2).sum()) ** 1.5
    acc = num / den if den > 0 else 0.0
    zs = stats.norm.ppf([(1 - level) / 2, (1 + level) / 2])
    qs = stats.norm.cdf(z0 + (z0 + zs) / (1 - acc * (z0 + zs)))
    lo, hi = np.quantile(boots, qs)
    return theta, float(lo), float(hi)


# ----------------------------------------------------------------------------------------------
# group-sequential thresholds
# ----------------------------------------------------------------------------------------------


def obf_spending(alpha: float, t: float) -> float:
    """Lan-DeMets O'Brien-Fleming-type spending function, one-sided alpha: 2 - 2 Phi(z_{1-alpha/2}/sqrt(t))."""
    return float(2 * stats.norm.sf(stats.norm.isf(alpha / 2) / math.sqrt(t)))


def boundaries_integration(alpha, fractions, step=0.005):
    """Efficacy boundaries c_k on the Z scale by recursive numerical integration of the Brownian
    motion B(t) (Z_k = B(t_k)/sqrt(t_k)), one-sided, no futility bound."""
    spend = [obf_spending(alpha, t) for t in fractions]
    incr = np.diff([0.0, *spend])
    cs = []
    grid = None
    dens = None  # sub-density of B(t_{k-1}) on grid, restricted to no crossing so far
    prev_t = 0.0
    for k, (t, a_k) in enumerate(zip(fractions, incr, strict=True)):
        if k == 0:
            c = stats.norm.isf(a_k)
            cs.append(float(c))
            hi = c * math.sqrt(t)
            grid = np.linspace(-10 * math.sqrt(t), hi, int((hi + 10 * math.sqrt(t)) / step) + 1)
            dens = stats.norm.pdf(grid, scale=math.sqrt(t))
            prev_t = t
            continue
        dt = t - prev_t
        sd = math.sqrt(dt)

        def cross(c, dens=dens, grid=grid, t=t, sd=sd, a_k=a_k):
            return np.trapezoid(dens * stats.norm.sf((c * math.sqrt(t) - grid) / sd), grid) - a_k

        c = optimize.brentq(cross, 0.5, 8.0, xtol=1e-12)
        cs.append(float(c))
        hi = c * math.sqrt(t)
        new_grid = np.linspace(-10 * math.sqrt(t), hi, int((hi + 10 * math.sqrt(t)) / step) + 1)
        kern = stats.norm.pdf((new_grid[:, None] - grid[None, :]) / sd) / sd
        dens = np.trapezoid(kern * dens[None, :], grid, axis=1)
        grid = new_grid
        prev_t = t
    return cs, spend


def _mvn_cdf(upper, corr):
    upper = np.asarray(upper, float)
    if len(upper) == 1:
        return float(stats.norm.cdf(upper[0]))
    return float(
        stats.multivariate_normal.cdf(
            upper, mean=np.zeros(len(upper)), cov=corr, maxpts=500_000, abseps=1e-8, releps=1e-8
        )
    )


def _corr(fractions):
    return np.array([[math.sqrt(min(a, b) / max(a, b)) for b in fractions] for a in fractions])


def boundaries_mvn(alpha, fractions):
    """The same by scipy's multivariate normal CDF (Genz), as a cross-check."""
    spend = [obf_spending(alpha, t) for t in fractions]
    corr = _corr(fractions)
    cs = [float(stats.norm.isf(spend[0]))]
    for k in range(1, len(fractions)):
        prev = _mvn_cdf(cs, corr[:k, :k])

        def f(c, prev=prev, k=k):
            # P(no cross before k) - P(no cross through k) = P(first cross at k)
            return (prev - _mvn_cdf([*cs, c], corr[: k + 1, : k + 1])) - (spend[k] - spend[k - 1])

        cs.append(float(optimize.brentq(f, 0.5, 8.0, xtol=1e-10)))
    return cs


def section_thresholds(plan: dict) -> list[float]:
    hr("A. Nominal one-sided thresholds (Lan-DeMets O'Brien-Fleming spending, one-sided alpha per primary)")
    alpha = float(plan["looks"]["alpha_per_primary"])
    seeds = plan["looks"]["seeds"]
    fractions = [s / seeds[-1] for s in seeds]
    cs, spend = boundaries_integration(alpha, fractions)
    cs2 = boundaries_mvn(alpha, fractions)
    nominal = [float(stats.norm.sf(c)) for c in cs]
    print(f"alpha per primary {alpha}; looks at {seeds} seeds per arm; information fractions {fractions}")
    print(
        f"{'look':>4} {'t':>6} {'spent alpha(t)':>15} {'z (integration)':>16} {'z (scipy mvn)':>14} "
        f"{'nominal p':>11} {'docs':>8} {'agree to docs rounding':>24}"
    )
    for k, t in enumerate(fractions):
        doc = DOC_THRESHOLDS[k] if k < len(DOC_THRESHOLDS) else float("nan")
        digits = len(f"{doc}".split(".")[1].lstrip("0"))  # significant digits stated
        agree = float(f"{nominal[k]:.{digits}g}") == doc
        print(
            f"{k + 1:>4} {t:6.3f} {spend[k]:15.8f} {cs[k]:16.6f} {cs2[k]:14.6f} {nominal[k]:11.7f} {doc:8} "
            f"{agree!s:>24}"
        )
    p_cross = 1 - _mvn_cdf(cs, _corr(fractions))
    ref, _ = boundaries_integration(0.025, [0.5, 0.75, 1.0])
    print(
        "sanity: the same code at one-sided alpha 0.025 gives z "
        + ", ".join(f"{c:.3f}" for c in ref)
        + " (the textbook/gsDesign Lan-DeMets OBF bounds for looks at 1/2, 3/4, 1: 2.963, 2.359, 2.014)"
    )
    print(f"check: P(Z_k >= c_k for some k | H0) = {p_cross:.7f} (should be {alpha})")
    print(
        f"smallest exact one-sided p at the first look's {seeds[0]} seeds: 2^-{seeds[0]} = {2.0 ** -seeds[0]:.3g} "
        f"(< {nominal[0]:.3g}: a first-look decision is possible only if every nonzero difference points one way "
        f"or nearly so)"
    )
    return nominal


# ----------------------------------------------------------------------------------------------
# sequential reading
# ----------------------------------------------------------------------------------------------


def look_tests(d, margin, thr, better=+1):
    d = np.asarray(d, float)
    dr = np.round(d, ROUND)
    up, down = ("greater", "less") if better > 0 else ("less", "greater")
    sup = signed_rank(dr, up)
    inf = signed_rank(dr, down)
    eq_lo = signed_rank(np.round(dr + margin, ROUND), "greater")  # d + margin > 0
    eq_hi = signed_rank(np.round(dr - margin, ROUND), "less")  # d - margin < 0
    p_eq = max(eq_lo["p"], eq_hi["p"])
    rej_sup, rej_inf, rej_eq = sup["p"] <= thr, inf["p"] <= thr, p_eq <= thr  # R7
    if rej_sup:
        decision = "superior"
    elif rej_inf:
        decision = "inferior"
    elif rej_eq:
        decision = "equivalent"
    else:
        decision = "open"
    # the scipy-default rule on the same data, to flag where the rule would matter
    sc = [
        signed_rank(dr, up, "scipy")["p"],
        signed_rank(dr, down, "scipy")["p"],
        max(
            signed_rank(np.round(dr + margin, ROUND), "greater", "scipy")["p"],
            signed_rank(np.round(dr - margin, ROUND), "less", "scipy")["p"],
        ),
    ]
    sc_dec = "superior" if sc[0] <= thr else "inferior" if sc[1] <= thr else "equivalent" if sc[2] <= thr else "open"
    return {
        "n": len(d),
        "n_nonzero": sup["n"],
        "mean": float(d.mean()),
        "p_sup": sup["p"],
        "p_inf": inf["p"],
        "p_eq_lo": eq_lo["p"],
        "p_eq_hi": eq_hi["p"],
        "p_eq": p_eq,
        "decision": decision,
        "method": sup["method"],
        "both_sup_and_eq": bool(rej_sup and rej_eq),
        "scipy_rule_decision": sc_dec,
        "scipy_rule_p": sc,
    }


def sequential_reading(pairs: dict, look_sizes, thresholds, margins, available_looks, verbose=True, stop_early=False):
    """pairs: {name: array of per-seed differences in seed order (the longest complete look)}.
    names: 'late_success', 'early_success' (primaries), 'control_late', 'control_early'.
    available_looks: looks whose runs are all complete (1-based, consecutive from 1)."""
    state = {k: None for k in pairs}  # name -> (decision, look)
    stop_look = None
    history = []
    gated = ("late_success", "early_success", "control_late")
    K = len(look_sizes)
    for look in available_looks:
        if stop_early and stop_look is not None:
            break  # a simulated study trains no look past its stop
        n = look_sizes[look - 1]
        thr = thresholds[look - 1]
        past_stop = stop_look is not None
        rows = {}
        for name, d in pairs.items():
            r = look_tests(d[:n], margins[name], thr)
            rows[name] = r
            if not past_stop and state[name] is None and r["decision"] != "open":
                state[name] = (r["decision"], look)
        history.append((look, n, thr, rows, dict(state), past_stop))
        if verbose:
            tag = "  [DEVIATION: trained past the stop; read for the record, changes no decision]" if past_stop else ""
            print(f"\n-- look {look}: {n} seeds per arm, nominal one-sided threshold {thr:.6f}{tag}")
            print(
                f"   {'endpoint':<15} {'n':>3} {'nz':>3} {'mean d':>9} {'p sup':>10} {'p inf':>10} "
                f"{'p d+m>0':>10} {'p d-m<0':>10} {'this look':>11} {'standing':>22} {'law':>7} {'scipy-rule':>10}"
            )
            for name, r in rows.items():
                st = state[name]
                standing = f"{st[0]} (look {st[1]})" if st else ("open" if look < K else "inconclusive at this size")
                flag = " !sup&eq" if r["both_sup_and_eq"] else ""
                print(
                    f"   {name:<15} {r['n']:>3} {r['n_nonzero']:>3} {r['mean']:>+9.4f} {r['p_sup']:>10.3g} "
                    f"{r['p_inf']:>10.3g} {r['p_eq_lo']:>10.3g} {r['p_eq_hi']:>10.3g} {r['decision']:>11} "
                    f"{standing:>22} {r['method']:>7} {r['scipy_rule_decision']:>10}{flag}"
                )
        if stop_look is None and all(state[g] is not None for g in gated):
            stop_look = look
            if verbose:
                print(f"   => the study STOPS at look {look}: both primaries and the control's late share are decided")
        elif stop_look is None and verbose:
            if look == K:
                print("   => last look: the study ends here; open primaries are 'inconclusive at this size'")
            else:
                print(f"   => the study GOES ON to look {look + 1}")
    final = {}
    for name in pairs:
        st = state[name]
        if st:
            final[name] = st[0]
        elif stop_look is not None or (available_looks and available_looks[-1] == K):
            final[name] = "inconclusive at this size"
        else:
            final[name] = "open (study goes on)"
    ended = stop_look if stop_look is not None else (K if available_looks and available_looks[-1] == K else None)
    return {"state": state, "final": final, "stop_look": stop_look, "ended_at": ended, "history": history}


# ----------------------------------------------------------------------------------------------
# B. the deciding study
# ----------------------------------------------------------------------------------------------


def load_study(root: Path, seeds, arms=ARMS):
    runs = {}
    for arm, algs in arms.items():
        for alg in algs:
            for s in seeds:
                runs[(arm, alg, s)] = load_run(root / arm / "study" / f"group{s}", alg)
    return runs


def per_run_table(runs: dict) -> pd.DataFrame:
    rows = []
    for (arm, alg, s), run in runs.items():
        if run is None or run.get("status") != "complete" or "log" not in run:
            continue
        e = endpoints(run)
        row = {"arm": arm, "algorithm": alg, "group": s}
        row.update(
            {
                k: e[k]
                for k in (
                    *EXPORTED,
                    "episodes_to_50",
                    "collapsed_blocks",
                    "greedy_evaluations",
                    "horizon",
                )
            }
        )
        row["restricted_episodes_to_50"] = e["episodes_to_50"]
        row["resumed"] = len(run["manifest"].get("sessions", [])) > 1
        row["problems"] = "; ".join(e["problems"])
        rows.append(row)
    return pd.DataFrame(rows)


def compare_tables(mine: pd.DataFrame, theirs: pd.DataFrame, label: str, columns=None):
    keys = [k for k in ("arm", "setting", "algorithm", "group") if k in mine.columns and k in theirs.columns]
    cols = columns or [c for c in theirs.columns if c in mine.columns and c not in keys]
    merged = mine.merge(theirs, on=keys, how="outer", suffixes=("_mine", "_pkg"), indicator=True)
    only_m, only_p = (merged["_merge"] == "left_only").sum(), (merged["_merge"] == "right_only").sum()
    both = merged[merged["_merge"] == "both"]
    print(f"{label}: {len(both)} rows matched on {keys}; only in mine {only_m}, only in the package's {only_p}")
    worst = {}
    for c in cols:
        a = pd.to_numeric(
            both[f"{c}_mine"].map(lambda v: float(v) if not isinstance(v, str) else float(v == "True")), errors="coerce"
        ).to_numpy(float)
        b = pd.to_numeric(
            both[f"{c}_pkg"].map(lambda v: float(v) if not isinstance(v, str) else float(v == "True")), errors="coerce"
        ).to_numpy(float)
        diff = np.abs(a - b)
        rel = diff / np.maximum(np.abs(b), 1e-300)
        i = int(np.nanargmax(diff)) if np.isfinite(diff).any() else 0
        worst[c] = float(np.nanmax(diff)) if len(diff) else float("nan")
        nmis = int((diff > 1e-12 + 1e-8 * np.abs(b)).sum())
        where = ",".join(f"{k}={both.iloc[i][k]}" for k in keys) if len(both) else ""
        print(
            f"   {c:<26} max |mine - package| = {worst[c]:.3g} (max rel {np.nanmax(rel) if len(rel) else 0:.2g}; "
            f"rows differing beyond 1e-8 rel: {nmis}; worst at {where})"
        )
        if nmis:
            FAILURES.append(f"{label}: {c} differs on {nmis} rows")
    if only_m or only_p:
        FAILURES.append(f"{label}: {only_m} rows only in mine, {only_p} only in the package's")
    return worst


def control_checks(pc_set: dict, r: dict, runs: dict, complete: dict, group: int) -> list[str]:
    """The positive control's run against the plan: its learning rates the plan's and half the
    comparison TD3's of the same group, nothing else changed."""
    a = r["manifest"]["config"]["agent"]
    msgs = []
    for f, v in pc_set.items():
        if not math.isclose(a[f.split(".")[1]], v, rel_tol=1e-12):
            msgs.append(f"{f} {a[f.split('.')[1]]} != plan {v}")
    tk = ("comparison", "td3", group)
    if not complete.get(tk):
        return msgs
    b = runs[tk]["manifest"]["config"]["agent"]
    for f in ("actor_lr", "critic_lr"):
        if not math.isclose(a[f], 0.5 * b[f], rel_tol=1e-9):
            msgs.append(f"{f} is not 0.5 x the comparison TD3's")
    b = runs[tk]["manifest"]["config"]
    c = r["manifest"]["config"]
    other = [
        f
        for f in set(c["agent"]) | set(b["agent"])
        if f not in ("actor_lr", "critic_lr") and c["agent"].get(f) != b["agent"].get(f)
    ]
    other += [f"env.{f}" for f in set(c["env"]) | set(b["env"]) if c["env"].get(f) != b["env"].get(f)]
    if other:
        msgs.append(f"differs from the comparison TD3 beyond the learning rates: {sorted(other)}")
    return msgs


def check_manifests(plan: dict, runs: dict, complete: dict) -> None:
    """The complete runs' manifests against the plan: groups, the control's learning rates (the plan's,
    half the comparison TD3's, nothing else changed), one seed per group, the base's widths and action
    scaling."""
    pc_set = plan["controls"]["positive_control"]["set"]
    flagged: dict[str, list] = {}
    for key, r in runs.items():
        if not complete[key]:
            continue
        msgs = []
        if r["manifest"].get("group") not in (None, key[2]):
            msgs.append(f"manifest group {r['manifest'].get('group')}")
        if key[0] == "positive_control":
            msgs += control_checks(pc_set, r, runs, complete, key[2])
        seeds_of_group = {runs[k]["manifest"].get("seed") for k in runs if k[2] == key[2] and complete[k]}
        if len(seeds_of_group) > 1:
            msgs.append(f"the runs of group {key[2]} have different seeds {sorted(seeds_of_group)}")
        if r["manifest"]["config"]["agent"].get("hidden_sizes") != [256, 256]:
            msgs.append("hidden_sizes not 256-256")
        if not r["manifest"]["config"]["agent"].get("normalize_critic_actions", False):
            msgs.append("critics not on scaled actions")
        for msg in msgs:
            flagged.setdefault(msg, []).append(f"{key[0]}/{key[1]}/{key[2]}")
    for msg, where in flagged.items():
        print(f"   MANIFEST CHECK: {msg}: {len(where)} run(s), e.g. {', '.join(where[:3])}")
        FAILURES.append(f"manifest check: {msg}")


def section_study(data: Path, plan: dict, thresholds, out: Path | None) -> dict | None:
    """Section B; the sequential reading's result once a look is complete."""
    hr("B. The deciding study (data/confirmatory_third)")
    root = data / "confirmatory_third"
    first, count = plan["seeds"]["first"], plan["seeds"]["count"]
    seeds = list(range(first, first + count))
    look_sizes = plan["looks"]["seeds"]
    margins_plan = {k: float(v["margin"]) for k, v in plan["endpoints"].items()}
    print(
        f"plan: seeds {seeds[0]}-{seeds[-1]}, looks {look_sizes}, primaries {list(plan['endpoints'])} "
        f"with margins {margins_plan}"
    )
    runs = load_study(root, seeds)
    complete = {k: (r is not None and r.get("status") == "complete" and "log" in r) for k, r in runs.items()}
    available = []
    for k, n in enumerate(look_sizes, start=1):
        need = [key for key in runs if key[2] in seeds[:n]]
        done = sum(complete[key] for key in need)
        status = "complete" if done == len(need) else "incomplete"
        print(f"look {k}: seeds {seeds[0]}-{seeds[n - 1]}: {done} of {len(need)} runs complete -> {status}")
        if done == len(need) and (not available or available[-1] == k - 1):
            available.append(k)
    check_manifests(plan, runs, complete)
    table = per_run_table(runs)
    if len(table):
        print(
            f"complete runs: {len(table)}; resumed (more than one session in the manifest): "
            f"{int(table['resumed'].sum())}; runs with log problems: {int((table['problems'] != '').sum())}"
        )
        for _, r in table[table["problems"] != ""].iterrows():
            print(f"   LOG PROBLEM {r.arm}/{r.algorithm}/{r.group}: {r.problems}")
            FAILURES.append(f"log problem {r.arm}/{r.algorithm}/{r.group}")
    if out is not None and len(table):
        table.to_csv(out / "confirmatory_third_endpoints_recomputed.csv", index=False)
    if not available:
        print("\nno look is complete: nothing is read (the plan reads only complete looks).")
        compare_export(data, table)
        return None
    return read_looks(data, plan, table, seeds, available, thresholds)


def read_looks(data: Path, plan: dict, table: pd.DataFrame, seeds: list, available: list, thresholds) -> dict:
    """The sequential reading of the complete looks (R6-R9), the estimates and secondaries at the
    stopping look, the per-seed primaries, and the diffs against the package's exports."""
    look_sizes = plan["looks"]["seeds"]
    margins_plan = {k: float(v["margin"]) for k, v in plan["endpoints"].items()}
    sec_margins = {k: float(v["margin"]) for k, v in plan["secondary_endpoints"].items()}
    n_max = look_sizes[available[-1] - 1]
    use = seeds[:n_max]
    tab = table.set_index(["arm", "algorithm", "group"])

    def col(arm, alg, c):
        return np.array([tab.loc[(arm, alg, s), c] for s in use], float)

    A = {c: col("comparison", "atrtd3", c) for c in PRIMARIES + SECONDARIES}
    T = {c: col("comparison", "td3", c) for c in PRIMARIES + SECONDARIES}
    P = {c: col("positive_control", "td3", c) for c in PRIMARIES}
    pairs = {
        "late_success": A["late_success"] - T["late_success"],
        "early_success": A["early_success"] - T["early_success"],
        "control_late": T["late_success"] - P["late_success"],  # R9: TD3 - its handicap
        "control_early": T["early_success"] - P["early_success"],
    }
    margins = {
        "late_success": margins_plan["late_success"],
        "early_success": margins_plan["early_success"],
        "control_late": margins_plan["late_success"],
        "control_early": margins_plan["early_success"],
    }
    res = sequential_reading(pairs, look_sizes, thresholds, margins, available)
    print("\nstanding decisions:")
    for name, dec in res["final"].items():
        print(f"   {name:<15} {dec}")
    det = res["state"]["control_late"]
    print(
        f"positive control detected (TD3 decided superior to its handicap on the late share): "
        f"{bool(det and det[0] == 'superior')}"
        + ("" if (det and det[0] == "superior") else "  -> qualifies every verdict" if det else "")
    )
    end = res["ended_at"]
    if end is None:
        print("the study goes on: estimates and secondaries are read at the stopping look only")
    else:
        n = look_sizes[end - 1]
        print(f"\nestimates at the stopping look {end} ({n} seeds; descriptive, not adjusted; own bootstrap stream):")
        for name in ("late_success", "early_success"):
            th, lo, hi = bca(A[name][:n], T[name][:n], lambda x, y: float(np.mean(x - y)))
            print(f"   {name:<15} mean ATRTD3 - TD3 {th:+.4f} [{lo:+.4f}, {hi:+.4f}] 95% BCa")
        td3_late = T["late_success"][:n].mean()
        mark = 1 - td3_late < margins["late_success"]
        print(
            f"   ceiling: TD3's mean late share {td3_late:.4f}; 1 - it = {1 - td3_late:.4f} "
            f"{'<' if mark else '>='} margin {margins['late_success']:.4f} -> "
            f"{'late equivalence marked: says only not worse by more than the margin' if mark else 'no mark'}"
        )
        secondaries(A, T, sec_margins, n, alpha=float(plan["alpha"]))
    print("\nper-seed primaries (d = ATRTD3 - TD3; control d = TD3 - TD3 x0.5 lr):")
    print(
        f"{'group':>6} {'A late':>7} {'T late':>7} {'P late':>7} {'d late':>8} {'c late':>8} | "
        f"{'A early':>8} {'T early':>8} {'P early':>8} {'d early':>8} {'c early':>8}"
    )
    for i, s in enumerate(use):
        print(
            f"{s:>6} {A['late_success'][i]:7.3f} {T['late_success'][i]:7.3f} {P['late_success'][i]:7.3f} "
            f"{pairs['late_success'][i]:+8.3f} {pairs['control_late'][i]:+8.3f} | {A['early_success'][i]:8.4f} "
            f"{T['early_success'][i]:8.4f} {P['early_success'][i]:8.4f} {pairs['early_success'][i]:+8.4f} "
            f"{pairs['control_early'][i]:+8.4f}"
        )
    compare_export(data, table)
    compare_looks(data, res)
    return res


def secondaries(A, T, margins, n, alpha):
    print(
        f"\nsecondaries at the stopping look ({n} seeds; two-sided, alpha {alpha}, Benjamini-Hochberg over "
        f"{len(SECONDARIES)}; TOST by paired t; R10):"
    )
    rows = []
    for c in SECONDARIES:
        x, y = A[c][:n], T[c][:n]
        d = x - y
        if c == "collapsed":
            t = mcnemar_exact(x, y)
            p, how = t["p"], f"McNemar exact (only ATRTD3 {t['b']}, only TD3 {t['c']})"
        else:
            t = signed_rank(d, "two-sided")
            p, how = t["p"], f"signed-rank ({t['method']})"
        rows.append((c, d.mean(), p, tost_t(d, margins[c]), how))
    adj = bh([r[2] for r in rows])
    for (c, m, p, tp, how), pa in zip(rows, adj, strict=True):
        lower = c in LOWER_IS_BETTER
        if pa < alpha:
            verdict = "better" if (m < 0) == lower else "worse"
        elif tp < alpha:
            verdict = f"equivalent within ±{margins[c]:.3g}"
        else:
            verdict = "inconclusive"
        print(f"   {c:<24} mean d {m:+.4g}  p {p:.3g}  BH {pa:.3g}  TOST p {tp:.3g}  {verdict:<28} [{how}]")
    for c, claim in (("late_score", 0.4989), ("late_distance_variance", 0.8927)):
        x, y = A[c][:n], T[c][:n]
        lower = c in LOWER_IS_BETTER
        stat = (
            (lambda a, b: (np.mean(b) - np.mean(a)) / abs(np.mean(b)))
            if lower
            else (lambda a, b: (np.mean(a) - np.mean(b)) / abs(np.mean(b)))
        )
        th, lo, hi = bca(x, y, stat)
        crosses = y.min() < 0 < y.max()
        verdict = (
            "inconclusive (TD3's values cross zero)"
            if crosses
            else "reproduced"
            if lo >= claim
            else "not reproduced"
            if hi < claim
            else "inconclusive"
        )
        print(
            f"   relative improvement of the mean, {c}: {th:+.3f} [{lo:+.3f}, {hi:+.3f}] vs the paper's "
            f"+{claim:.2%}: {verdict}"
        )


def compare_export(data: Path, table: pd.DataFrame):
    path = data / "tables" / "confirmatory_third_endpoints.csv"
    print()
    if not path.exists():
        print(f"export {path} does not exist yet: nothing to diff.")
        return
    theirs = pd.read_csv(path)
    if not len(table):
        print(f"export {path} exists ({len(theirs)} rows) but no run here is complete: nothing to diff.")
        return
    compare_tables(table, theirs, f"diff against {path}")


PAIRS = {
    "late_success": ("comparison", "late_success"),
    "early_success": ("comparison", "early_success"),
    "control_late": ("positive_control", "late_success"),
    "control_early": ("positive_control", "early_success"),
}
"""Each sequential pair of this script, as the package's looks table names it (pair, endpoint)."""


def looks_rows(res: dict) -> pd.DataFrame:
    """This script's per-look tests (the history of sequential_reading) as the package's looks table
    names them (index look, pair, endpoint)."""
    rows = []
    for look, n, thr, tests, state, _ in res["history"]:
        for name, (pair, endpoint) in PAIRS.items():
            r = tests[name]
            rows.append(
                {
                    "look": look,
                    "pair": pair,
                    "endpoint": endpoint,
                    "seeds": n,
                    "threshold": thr,
                    "mean_difference": r["mean"],
                    "p_superiority": r["p_sup"],
                    "p_inferiority": r["p_inf"],
                    "p_equivalence": r["p_eq"],
                    "decision": state[name][0] if state[name] else "open",
                }
            )
    return pd.DataFrame(rows).set_index(["look", "pair", "endpoint"]).sort_index()


def compare_looks(data: Path, res: dict) -> None:
    """This script's per-look tests against the package's data/tables/confirmatory_third_looks.csv:
    the same rows, p-values to 1e-8 relative, the same standing decisions; the thresholds to 1e-4
    relative (two integrations of the same normal law)."""
    path = data / "tables" / "confirmatory_third_looks.csv"
    print()
    if not path.exists():
        print(f"export {path} does not exist: nothing to diff.")
        FAILURES.append(f"{path.name} missing while a look is complete")
        return
    mine = looks_rows(res)
    theirs = pd.read_csv(path).set_index(["look", "pair", "endpoint"]).sort_index()
    print(f"diff against {path}: {len(mine)} rows here, {len(theirs)} in the package's")
    if not mine.index.equals(theirs.index):
        FAILURES.append(f"{path.name}: rows differ ({list(mine.index)} vs {list(theirs.index)})")
        print("   ROWS DIFFER")
        return
    tolerances = {"seeds": 0, "threshold": 1e-4, "mean_difference": 1e-8}
    for column in ("seeds", "threshold", "mean_difference", "p_superiority", "p_inferiority", "p_equivalence"):
        a, b = mine[column].to_numpy(float), theirs[column].to_numpy(float)
        rel = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))
        bad = rel > tolerances.get(column, 1e-8)
        print(f"   {column:<16} max rel |mine - package| = {rel:.2g}{'  DIFFERS' if bad else ''}")
        if bad:
            FAILURES.append(f"{path.name}: {column} differs (rel {rel:.2g})")
    differing = mine.index[mine["decision"] != theirs["decision"]]
    print(
        f"   decision         differs on {len(differing)} rows{': ' + str(list(differing)) if len(differing) else ''}"
    )
    if len(differing):
        FAILURES.append(f"{path.name}: decisions differ on {list(differing)}")


# ----------------------------------------------------------------------------------------------
# C. validations
# ----------------------------------------------------------------------------------------------


def validate_base_pilot(data: Path, plan: dict):
    hr("C1. Endpoints: the base pilot (data/pilot/td3_256*, TD3, 16 seeds) vs data/tables/base_pilot_endpoints.csv")
    theirs = pd.read_csv(data / "tables" / "base_pilot_endpoints.csv")
    rows = []
    for setting in sorted(theirs["setting"].unique()):
        for g in sorted(theirs.loc[theirs.setting == setting, "group"]):
            run = load_run(data / "pilot" / setting / "study" / f"group{g}", "td3")
            e = endpoints(run)
            rows.append(
                {
                    "group": g,
                    "setting": setting,
                    **{
                        k: e[k]
                        for k in (
                            "late_success",
                            "greedy_success",
                            "episodes_to_50",
                            "early_success",
                            "collapsed",
                            "late_score",
                            "late_final_distance",
                            "late_distance_variance",
                            "collapsed_blocks",
                        )
                    },
                    "log_episodes_to_50": math.log(e["episodes_to_50"]),
                    "learned": (e["late_success"] >= 0.8) and (e["greedy_success"] >= 0.8),
                    "windows": e["window_shares"],
                    "problems": "; ".join(e["problems"]),
                }
            )
    mine = pd.DataFrame(rows)
    if (mine["problems"] != "").any():
        print("log problems:", mine.loc[mine.problems != "", ["setting", "group", "problems"]].to_string())
    compare_tables(mine.drop(columns=["windows", "problems"]), theirs, "base pilot endpoints")
    exported = theirs.set_index(["setting", "group"])
    exported_collapse = (
        exported.loc[list(zip(mine.setting, mine.group, strict=True)), "collapsed"].astype(int).to_numpy()
    )
    print(
        f"   collapse by consecutive 500-episode blocks instead of rolling windows: differs from the export on "
        f"{int((mine['collapsed_blocks'] != exported_collapse).sum())} runs"
    )
    win = pd.read_csv(data / "tables" / "base_pilot_windows.csv")
    worst = 0.0
    for setting, sub in mine.groupby("setting"):
        med = np.median(np.vstack(sub["windows"].to_numpy()), axis=0)
        ref = win[win.setting == setting].sort_values("episode")["median_success"].to_numpy()
        worst = max(worst, float(np.max(np.abs(med[: len(ref)] - ref))))
    print(f"   base_pilot_windows.csv (median over seeds of each 500-episode block's share): max |diff| {worst:.3g}")
    # the plan's margins from TD3's base-pilot means on td3_256_scaled
    s = mine[mine.setting == plan["setting"]]
    means = {
        c: s[c].mean()
        for c in (
            "late_success",
            "early_success",
            "greedy_success",
            "late_final_distance",
            "late_score",
            "late_distance_variance",
        )
    }
    claims = {
        "late_success": 0.1590,
        "early_success": 0.25,
        "greedy_success": 0.1590,
        "late_final_distance": 0.1590,
        "late_score": 0.4989,
        "late_distance_variance": 0.8927,
    }
    print(f"   the plan's margins recomputed as claim x TD3's base-pilot mean on {plan['setting']} (16 seeds):")
    allm = {
        **{k: v["margin"] for k, v in plan["endpoints"].items()},
        **{k: v["margin"] for k, v in plan["secondary_endpoints"].items()},
    }
    for c, f in claims.items():
        print(
            f"      {c:<24} mean {means[c]:.6g} x {f} = {means[c] * f:.6g}   plan {allm[c]:.6g}   "
            f"rel diff {abs(means[c] * f - allm[c]) / allm[c]:.2g}"
        )
    print(
        f"      SD over seeds: late {s['late_success'].std(ddof=1):.3f}, "
        f"first half {s['early_success'].std(ddof=1):.3f}"
        f" (docs: 0.120, 0.088); collapsed {int(s['collapsed'].sum())} of 16, median greedy "
        f"{s['greedy_success'].median():.3f} (docs: 0, 0.82)"
    )
    return mine


def second_study_pairs(data: Path, table: pd.DataFrame):
    t = table.set_index(["arm", "algorithm", "group"])
    comp = list(range(353, 395))
    neg = list(range(395, 437))

    def v(arm, alg, seeds, c):
        return np.array([t.loc[(arm, alg, s), c] for s in seeds], float)

    return t, comp, neg, v


def validate_second(data: Path):
    hr("C2. Endpoints and tests: the second confirmatory study (data/confirmatory_second)")
    root = data / "confirmatory_second"
    theirs = pd.read_csv(data / "tables" / "confirmatory_second_endpoints.csv")
    arms = {"comparison": ("atrtd3", "td3"), "positive_control": ("td3",), "negative_control": ("td3",)}
    runs = {}
    for arm, algs in arms.items():
        for alg in algs:
            for s in sorted(theirs.loc[(theirs.arm == arm) & (theirs.algorithm == alg), "group"]):
                runs[(arm, alg, s)] = load_run(root / arm / "study" / f"group{s}", alg)
    mine = per_run_table(runs)
    mine["restricted_episodes_to_50"] = mine["episodes_to_50"]
    bad = mine[mine["problems"] != ""]
    if len(bad):
        print("log problems:", bad[["arm", "algorithm", "group", "problems"]].to_string())
    compare_tables(
        mine,
        theirs,
        "second study endpoints",
        ["restricted_episodes_to_50", "late_success", "greedy_success", "collapsed"],
    )
    m2 = mine.merge(theirs, on=["arm", "algorithm", "group"], suffixes=("", "_pkg"))
    print(
        f"   collapse by consecutive 500-episode blocks instead of rolling windows: differs on "
        f"{int((m2['collapsed_blocks'] != m2['collapsed_pkg']).sum())} runs "
        f"(rolling, this script's reading: {int((m2['collapsed'] != m2['collapsed_pkg']).sum())})"
    )
    print(f"   greedy late evaluations per run: {sorted(mine['greedy_evaluations'].unique())}")

    tests = pd.read_csv(data / "tables" / "confirmatory_second_tests.csv")
    _, comp, neg, v = second_study_pairs(data, mine)
    pairs = {
        ("primary", "restricted_episodes_to_50"): ("comparison", "atrtd3", comp, "comparison", "td3", comp),
        ("primary", "late_success"): ("comparison", "atrtd3", comp, "comparison", "td3", comp),
        ("secondary", "greedy_success"): ("comparison", "atrtd3", comp, "comparison", "td3", comp),
        ("secondary", "collapsed"): ("comparison", "atrtd3", comp, "comparison", "td3", comp),
        ("positive_control", "restricted_episodes_to_50"): ("positive_control", "td3", comp, "comparison", "td3", comp),
        ("positive_control", "late_success"): ("positive_control", "td3", comp, "comparison", "td3", comp),
        ("negative_control", "restricted_episodes_to_50"): ("negative_control", "td3", neg, "comparison", "td3", comp),
        ("negative_control", "late_success"): ("negative_control", "td3", neg, "comparison", "td3", comp),
    }
    print(
        "\n   tests (the second study's rule: scipy-default signed-rank on d rounded to 9 decimals;"
        " one-sided toward the better direction for the primaries; Holm over the two primaries;"
        " BH over the secondaries; TOST by paired t):"
    )
    mine_rows = {}
    for (fam, ep), (xa, xg, xs, ya, yg, ys) in pairs.items():
        x, y = v(xa, xg, xs, ep), v(ya, yg, ys, ep)
        d = x - y
        lower = ep in LOWER_IS_BETTER
        two = signed_rank(d, "two-sided", "scipy")
        one = signed_rank(d, "less" if lower else "greater", "scipy")
        margin = float(tests.loc[(tests.family == fam) & (tests.endpoint == ep), "margin"].iloc[0])
        better = (x[:, None] < y[None, :]) if lower else (x[:, None] > y[None, :])
        pxb = float(np.mean(better + 0.5 * (x[:, None] == y[None, :])))
        mine_rows[(fam, ep)] = {
            "seeds": len(d),
            "mean_difference": d.mean(),
            "p": two["p"],
            "p_superiority": one["p"] if fam == "primary" else float("nan"),
            "tost_p": tost_t(d, margin),
            "p_x_better": pxb,
            "iqm_x": stats.trim_mean(x, 0.25),
            "iqm_y": stats.trim_mean(y, 0.25),
            "method": two["method"],
            "plan3_two": signed_rank(d, "two-sided", "plan")["p"],
            "plan3_one": signed_rank(d, "less" if lower else "greater", "plan")["p"],
            "scipy_two": _scipy_p(d, "two-sided"),
            "scipy_one": _scipy_p(d, "less" if lower else "greater"),
        }
    prim = [("primary", "restricted_episodes_to_50"), ("primary", "late_success")]
    for key, a in zip(prim, holm([mine_rows[k]["p"] for k in prim]), strict=True):
        mine_rows[key]["p_adjusted"] = a
    for key, a in zip(prim, holm([mine_rows[k]["p_superiority"] for k in prim]), strict=True):
        mine_rows[key]["p_superiority_adjusted"] = a
    sec = [("secondary", "greedy_success"), ("secondary", "collapsed")]
    for key, a in zip(sec, bh([mine_rows[k]["p"] for k in sec]), strict=True):
        mine_rows[key]["p_adjusted"] = a
    for fam in ("positive_control", "negative_control"):
        for ep in ("restricted_episodes_to_50", "late_success"):
            mine_rows[(fam, ep)]["p_adjusted"] = mine_rows[(fam, ep)]["p"]
    cols = [
        "mean_difference",
        "p",
        "p_superiority",
        "p_adjusted",
        "p_superiority_adjusted",
        "tost_p",
        "p_x_better",
        "iqm_x",
        "iqm_y",
    ]
    worst = {c: 0.0 for c in cols}
    print(f"   {'family/endpoint':<44} {'law':>7} " + " ".join(f"{c[:12]:>12}" for c in cols[:6]))
    for _, r in tests.iterrows():
        mr = mine_rows[(r.family, r.endpoint)]
        line = []
        for c in cols:
            a, b = mr.get(c, float("nan")), r[c]
            if pd.isna(b) and (pd.isna(a)):
                line.append("–")
                continue
            rel = abs(a - b) / max(abs(b), 1e-300)
            worst[c] = max(worst[c], rel)
            line.append(f"{rel:.1e}")
        print(f"   {r.family + '/' + r.endpoint:<44} {mr['method']:>7} " + " ".join(f"{s:>12}" for s in line[:6]))
    print("   (cells: relative |mine - package|)")
    print("   largest relative difference per column: " + ", ".join(f"{c} {w:.2g}" for c, w in worst.items()))
    print(
        "\n   own signed-rank vs scipy.stats.wilcoxon (default method) on the same d, and the third plan's rule (R6):"
    )
    for key, mr in mine_rows.items():
        print(
            f"   {key[0] + '/' + key[1]:<44} two-sided own {mr['p']:.6g} scipy {mr['scipy_two']:.6g} | "
            f"one-sided plan-3 rule {mr['plan3_one']:.6g} "
            f"vs scipy rule {mr['scipy_one']:.6g} | plan-3 two-sided {mr['plan3_two']:.6g}"
        )
    # McNemar for collapse (the third plan's test) against the second's signed-rank on 0/1
    x, y = v("comparison", "atrtd3", comp, "collapsed"), v("comparison", "td3", comp, "collapsed")
    mc = mcnemar_exact(x, y)
    print(
        f"\n   collapse: only ATRTD3 {mc['b']}, only TD3 {mc['c']}; McNemar exact p {mc['p']:.3g} "
        f"(the third plan's test) vs the second's signed-rank-normal p "
        f"{mine_rows[('secondary', 'collapsed')]['p']:.3g} "
        f"(second-study.md's erratum: 0.61 vs 0.44); counts collapsed: ATRTD3 {int(x.sum())}, TD3 {int(y.sum())} "
        f"(docs: 14, 17)"
    )
    return mine


def _scipy_p(d, alternative):
    d = np.round(np.asarray(d, float), ROUND)
    if not (d != 0).any():
        return float("nan")
    return float(stats.wilcoxon(d, zero_method="wilcox", alternative=alternative).pvalue)


def validate_calibration(data: Path):
    hr("C3. Endpoints: the third round's held-out runs and calibration (seeds 145-150) vs docs/third-study-base.md")
    seeds = list(range(145, 151))

    def get(path, alg):
        return [endpoints(load_run(data / path / "study" / f"group{s}", alg)) for s in seeds]

    td3 = get("held_out_third/third_tuned", "td3")
    base = np.array([e["late_success"] for e in td3])
    base_e = np.array([e["early_success"] for e in td3])
    docs = {
        0.7: (3, -0.048, 0.123, 4, -0.114, 0.138),
        0.5: (5, -0.096, 0.139, 6, -0.170, 0.065),
        0.25: (6, -0.367, 0.232, 6, -0.321, 0.097),
    }
    print(
        f"   {'x lr':>5} {'late: worse':>12} {'mean':>8} {'SD':>7} | {'first half: worse':>18} {'mean':>8} "
        f"{'SD':>7}   (docs in brackets)"
    )
    for f, tag in ((0.7, "x70"), (0.5, "x50"), (0.25, "x25")):
        h = get(f"calibration_third/td3_lr_{tag}", "td3")
        dl = np.array([e["late_success"] for e in h]) - base
        de = np.array([e["early_success"] for e in h]) - base_e
        dc = docs[f]
        print(
            f"   {f:>5} {int((dl < 0).sum()):>5} [{dc[0]}] {dl.mean():+8.3f} [{dc[1]:+.3f}] "
            f"{dl.std(ddof=1):6.3f} [{dc[2]}] | "
            f"{int((de < 0).sum()):>9} [{dc[3]}] {de.mean():+8.3f} [{dc[4]:+.3f}] {de.std(ddof=1):6.3f} [{dc[5]}]"
        )
    print(f"   TD3 at its kept constants: mean late share {base.mean():.3f} (docs 0.896)")
    for arm, alg, doc in (
        ("third_tuned", "td3", 0.896),
        ("third_defaults", "td3", 0.718),
        ("third_tuned", "atrtd3", -0.049),
        ("third_defaults", "atrtd3", 0.737),
    ):
        es = get(f"held_out_third/{arm}", alg)
        score = np.mean([e["late_success"] for e in es]) - np.mean([e["collapsed"] for e in es])
        print(f"   held-out objective (late share - share collapsed), {alg} {arm}: {score:.3f} (docs {doc})")
    atr = get("held_out_third/third_defaults", "atrtd3")
    sd_a = np.std([e["early_success"] for e in atr], ddof=1)
    pilot = [
        endpoints(load_run(data / "pilot/td3_256_scaled/study" / f"group{g}", "td3"))["early_success"]
        for g in (101, 102, 103, 104, 105, 106, 107, 108, 109, 110, 139, 140, 141, 142, 143, 144)
    ]
    sd_t = np.std(pilot, ddof=1)
    ratio = sd_a**2 / sd_t**2
    print(
        f"   size decision: ATRTD3 first-half SD {sd_a:.3f} (docs 0.121), TD3 pilot {sd_t:.3f} (docs 0.088), "
        f"variance ratio {ratio:.2f} (docs 1.88), F(5,15) upper-tail p {stats.f.sf(ratio, 5, 15):.2f} (docs 0.16)"
    )


def validate_signed_rank_code():
    hr("C4. Signed-rank code vs scipy.stats.wilcoxon on random data")
    rng = np.random.default_rng(1)
    worst = {"exact": 0.0, "normal": 0.0, "permutation": 0.0}
    for trial in range(204):
        n = int(rng.integers(5, 45))
        if trial < 100:
            d = rng.normal(0.2, 1, n)  # no ties: exact
        elif trial < 200:
            d = rng.integers(-6, 9, n) / 500  # ties and zeros
        else:
            d = rng.integers(-3, 5, int(rng.integers(6, 11))) / 500  # small with ties: permutation (scipy's is slow)
        if not (np.round(d, 9) != 0).any():
            continue
        for alt in ("greater", "less", "two-sided") if trial < 200 else ("greater",):
            mine = signed_rank(d, alt, "scipy")
            ref = _scipy_p(d, alt)
            worst[mine["method"]] = max(worst[mine["method"]], abs(mine["p"] - ref))
    print(
        "   max |own p - scipy p| by law (scipy's default rule): " + ", ".join(f"{k} {v:.2g}" for k, v in worst.items())
    )
    d = np.array([3, -1, 4, 1.5, 5, 9, 2.6, 5.3, 5.8, 9.7, 11, 12.5, 13, 0]) / 500
    print(
        f"   e.g. 13 untied nonzero d + 1 zero: plan rule {signed_rank(d, 'greater')['method']} p "
        f"{signed_rank(d, 'greater')['p']:.5f}; scipy rule {signed_rank(d, 'greater', 'scipy')['method']} p "
        f"{signed_rank(d, 'greater', 'scipy')['p']:.5f}: from 14 seeds on, one zero difference moves scipy's "
        f"default from the exact law to the normal one, while the plan's words keep the exact law"
    )


def synthetic(thresholds, plan):
    hr("C5. The sequential rule end to end on synthetic pairs (28 seeds, shares quantized to 1/500 and 1/2500)")
    look_sizes = plan["looks"]["seeds"]
    m = {k: float(v["margin"]) for k, v in plan["endpoints"].items()}
    margins = {
        "late_success": m["late_success"],
        "early_success": m["early_success"],
        "control_late": m["late_success"],
        "control_early": m["early_success"],
    }
    rng = np.random.default_rng(2024)

    def draw(shift_late, shift_early, ctrl_late, ctrl_early, pair_sd=0.06, sd_late=0.12, sd_early=0.088):
        n = look_sizes[-1]
        base_l = rng.normal(0.79, sd_late, n)
        base_e = rng.normal(0.365, sd_early, n)

        def q(x, k):
            return np.clip(np.round(x * k), 0, k) / k

        td3_l, td3_e = q(base_l, 500), q(base_e, 2500)
        atr_l = q(base_l + shift_late + rng.normal(0, pair_sd, n), 500)
        atr_e = q(base_e + shift_early + rng.normal(0, pair_sd, n), 2500)
        pc_l = q(base_l + ctrl_late + rng.normal(0, pair_sd, n), 500)
        pc_e = q(base_e + ctrl_early + rng.normal(0, pair_sd, n), 2500)
        return {
            "late_success": atr_l - td3_l,
            "early_success": atr_e - td3_e,
            "control_late": td3_l - pc_l,
            "control_early": td3_e - pc_e,
        }

    scenarios = [
        ("large gain on both (+0.25, +0.2), strong control (-0.4)", (0.25, 0.20, -0.4, -0.3)),
        ("effects of the margins, control at -0.126", (m["late_success"], m["early_success"], -0.126, -0.17)),
        ("no effect, control at -0.126", (0.0, 0.0, -0.126, -0.17)),
        ("ATRTD3 worse (-0.3, -0.2), control at -0.126", (-0.3, -0.2, -0.126, -0.17)),
        ("small gain (+0.05, +0.04), noisy pairs (SD 0.2), control at -0.126", (0.05, 0.04, -0.126, -0.17, 0.2)),
        ("no effect, inert control (0)", (0.0, 0.0, 0.0, 0.0)),
    ]
    for title, args in scenarios:
        print(f"\n## scenario: {title}")
        pairs = draw(*args)
        r = sequential_reading(pairs, look_sizes, thresholds, margins, [1, 2, 3], stop_early=True)
        c = r["state"]["control_late"]
        print(
            f"   final: {r['final']}; "
            + (f"stops at look {r['stop_look']}" if r["stop_look"] else f"no stop, ends at look {r['ended_at']}")
            + "; control detected: "
            f"{bool(c and c[0] == 'superior')}"
        )
    print("\n## stickiness: a primary decided at look 1 stays decided although look 2 would not decide it")
    n = look_sizes[-1]
    d = np.concatenate([np.full(14, 0.3) + np.arange(14) / 500, -np.full(14, 0.3) - np.arange(14) / 500])
    pairs = {
        "late_success": d,
        "early_success": np.zeros(n) + rng.normal(0, 0.001, n).round(4),
        "control_late": np.full(n, 0.2) + np.arange(n) / 500,
        "control_early": np.full(n, 0.2),
    }
    r = sequential_reading(pairs, look_sizes, thresholds, margins, [1, 2, 3])
    print(f"   final: {r['final']}")


def demo_fake_study(data: Path, plan: dict, thresholds, where: Path):
    """Section B end to end on a fake deciding-study tree made of REAL logs of the second study
    (seeds 353-380 renamed 437-464; its positive control stands in for the x0.5 one): exercises the
    file reading, completeness per look, manifest checks, the reading, estimates, secondaries, the
    per-seed table and the export diff."""
    hr("C6. Section B end to end on a fake tree of real second-study logs (NOT the deciding study)")
    import shutil

    root = where / "fake_data"
    if root.exists():
        shutil.rmtree(root)
    (root / "confirmatory_third").mkdir(parents=True)
    (root / "tables").mkdir()
    shutil.copy(data / "confirmatory_third" / "preregistration.yaml", root / "confirmatory_third")
    src_root = data / "confirmatory_second"
    for i, seed in enumerate(range(plan["seeds"]["first"], plan["seeds"]["first"] + plan["seeds"]["count"])):
        for arm, algs in ARMS.items():
            for alg in algs:
                src = src_root / arm / "study" / f"group{353 + i}"
                dst = root / "confirmatory_third" / arm / "study" / f"group{seed}"
                dst.mkdir(parents=True, exist_ok=True)
                for suffix in (".csv.xz", ".eval.csv.xz"):
                    (dst / f"{alg}{suffix}").symlink_to(src / f"{alg}{suffix}")
                m = json.loads((src / f"{alg}.manifest.json").read_text())
                m["group"] = seed
                (dst / f"{alg}.manifest.json").write_text(json.dumps(m))
    runs = load_study(root / "confirmatory_third", range(437, 465))
    fake_export = per_run_table(runs)[["arm", "algorithm", "group", *EXPORTED]]
    fake_export.loc[0, "late_success"] += 0.002  # a planted discrepancy the diff must find
    fake_export.to_csv(root / "tables" / "confirmatory_third_endpoints.csv", index=False)
    print(
        f"fake tree at {root}; its export is this script's own table with late_success of the first row "
        f"moved by +0.002 (the diff below must report exactly that)"
    )
    before = len(FAILURES)
    res = section_study(root, plan, thresholds, None)
    looks = looks_rows(res)
    looks.iloc[0, looks.columns.get_loc("p_superiority")] *= 1.01  # a second planted discrepancy
    looks.to_csv(root / "tables" / "confirmatory_third_looks.csv")
    compare_looks(root, res)
    found = FAILURES[before:]
    del FAILURES[before:]  # the fake tree's findings are the demo's, not the study's
    planted = ["late_success differs on 1 rows", "p_superiority differs"]
    caught = all(any(p in f for f in found) for p in planted)
    print(f"the fake tree's findings: {found}")
    print(f"both planted discrepancies found: {caught}")
    if not caught:
        FAILURES.append("the demo's planted discrepancies were not both found")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / "data")
    ap.add_argument("--no-validate", action="store_true", help="skip section C")
    ap.add_argument(
        "--check", action="store_true", help="exit 1 when anything differs from the package's exports (FAILURES)"
    )
    ap.add_argument(
        "--out", type=Path, default=None, help="where the recomputed per-run table is written (default: not written)"
    )
    args = ap.parse_args()
    data = args.data.resolve()  # the demo's fake tree links to the logs under it
    plan = yaml.safe_load((data / "confirmatory_third" / "preregistration.yaml").read_text())
    pd.set_option("display.width", 200)
    thresholds = section_thresholds(plan)
    section_study(data, plan, thresholds, args.out)
    if not args.no_validate:
        validate_base_pilot(data, plan)
        validate_second(data)
        validate_calibration(data)
        validate_signed_rank_code()
        synthetic(thresholds, plan)
        with tempfile.TemporaryDirectory() as scratch:
            demo_fake_study(data, plan, thresholds, Path(scratch))
    hr("Summary")
    print("\n".join(f"DIFFERS: {f}" for f in FAILURES) or "every recomputed row and value equals the package's")
    return 1 if args.check and FAILURES else 0


if __name__ == "__main__":
    sys.exit(main())
