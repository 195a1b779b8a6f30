# The confirmatory study's pre-registration: every decision made before any of its runs, committed
# first (git log of this file, then of data/confirmatory/). `replicate confirm` trains what it says;
# the analysis (notebooks/13_confirmatory.ipynb) judges by it and prints anything it does that this
# file does not say as a deviation. Read by replication.experiments.preregistration.

question: >-
  In the paper-like task, at the tuned constants, does ATRTD3 (TD3 with rebirth, tetanic stimulation
  and amnesia) end more of its late training episodes reached and stopped than TD3 does, paired by
  seed, by at least the smallest effect of interest; or is any difference smaller than that?

# where and how: the pilot's setting in which tuned TD3 learns (64-64, 5,000 episodes, a new target
# every episode, 20-step episodes, critics seeing scaled actions), the tuning's constants with
# ATRTD3 on TD3's tuned learning rates and noise, so that ATRTD3 vs TD3 differs by its mechanisms only
setting: td3_64_scaled
constants: tuned_td3_base
algorithms: [atrtd3, td3, rtd3, ddpg]
runs_dir: data/confirmatory

# the seeds: the first of the confirmatory block (301-1000, disjoint from the readings', the pilot's,
# the held-out comparison's and the tuning's), as many as the power analysis below asks for
seeds: {first: 301, count: 26}

primary: [atrtd3, td3]
endpoints:
  # late-window Case-1 share, higher is better: the tuning's objective. Smallest effect of interest
  # 0.15, 23% of tuned TD3's held-out median (0.66): between the smallest relative improvements the
  # paper reports for ATRTD3 (15.90%, stability, and 25.27%, skill level, Fig. 11; its Fig. 9 claims
  # 49.89% and 89.27%). 0.10 would need 50 seeds per arm, more than this study can afford. The same
  # value is the equivalence margin: a smaller effect is beyond what the study can tell.
  late_success: {smallest_effect: 0.15, margin: 0.15}

secondary:
  - [atrtd3, rtd3]
  - [atrtd3, ddpg]
secondary_endpoints:
  # the paper's speed claim: the episode at which the rolling 100-episode Case-1 share first reaches
  # 50% (the horizon, 5,000, where it never does); 750 episodes is 15% of the horizon. 90% is not
  # used: 16 of 20 held-out TD3 seeds never reach it, so it would compare horizons.
  restricted_episodes_to_50: {smallest_effect: 750, margin: 750}

alpha: 0.05  # two-sided
corrections:
  primary: holm  # one primary test: Holm leaves its p-value as it is
  secondary: benjamini-hochberg  # over every secondary test: the secondary comparisons on every endpoint, and the primary comparison on the secondary endpoints
resamples: 10000  # paired bootstrap (BCa) of the mean per-seed difference

# how each test is decided, before the data are in. The unit is the seed: d_i = x_i - y_i, runs of one
# seed sharing the target sequence, the initial weights and the warm-up data.
decisions:
  test: >-
    two-sided Wilcoxon signed-rank test of the per-seed differences (scipy.stats.wilcoxon, its
    default method)
  difference: >-
    the test's corrected p-value below alpha; its direction is the sign of the mean difference,
    reported with the paired BCa interval, P(x > y) over seed pairs and the IQMs
  equivalence: >-
    TOST (two one-sided t-tests) of the mean difference against -margin and +margin, both below
    alpha; then "no effect as large as the margin"
  otherwise: >-
    neither; then "inconclusive at this size", never "no difference"
  censoring: >-
    a run that never reaches the rolling share counts as the horizon (5,000 episodes): a restricted
    time, compared as the others
  stability: >-
    each interval and verdict recomputed over 20 other bootstrap streams; the share of streams that
    agree is reported
  controls: >-
    the positive control is detected when its test rejects at alpha with the expected sign; the
    negative control passes when its test does not reject. Each control is compared with the
    comparison's TD3, the positive on the same seeds, the negative paired by position (seed 327 with
    301, 328 with 302, ...). A failed control is reported beside the verdicts and qualifies them.
  exclusions: >-
    none; every run counts. A run that fails is retrained with its seed (training is deterministic)
  logs: >-
    compact episode logs (RunConfig.log_format, which changes no number); replicate confirm sets it
  deviations: >-
    anything the analysis does that this file does not say is printed as a deviation, with why

# the power analysis: the per-seed differences ATRTD3 - TD3 of late_success in the held-out
# comparison (tuned constants, seeds 111-130; ATRTD3 there at the default learning rates and noise),
# centred and shifted to the smallest effect, resampled n at a time; the share of 2,000 simulated
# studies in which the Wilcoxon signed-rank test rejects at alpha
# (replication.analysis.confirmatory.seeds_for_power, simulation seed 0). seeds.count is the
# smallest n with power >= target (the loader checks it; a test recomputes the table from the data).
power:
  target: 0.8
  basis: {study: held_out, setting: tuned, pair: [atrtd3, td3], endpoint: late_success}
  simulations: 2000
  seed: 0
  table: {10: 0.343, 11: 0.3555, 12: 0.3925, 13: 0.444, 14: 0.506, 15: 0.5215, 16: 0.5485, 17: 0.577, 18: 0.6155, 19: 0.662, 20: 0.6785, 21: 0.696, 22: 0.7185, 23: 0.7495, 24: 0.774, 25: 0.789, 26: 0.8155}

controls:
  positive_control:
    # TD3 with exploration noise 0.1 (its default) instead of its tuned 0.022 on the same seeds:
    # the late share is measured on noisy training episodes, and in the tuning every TD3 trial with
    # noise >= 0.07 scored <= 0.50 against the best 0.73. Expected: worse than TD3, detected.
    algorithm: td3
    set: [agent.exploration_noise=0.1]
    expected_sign: -1
    why: TD3 with exploration noise 0.1 instead of its tuned 0.022 (a handicap of known direction)
  negative_control:
    # TD3 as in the comparison on the next 26 seeds (327-352), paired by position: two identical
    # configurations. Expected: no difference detected.
    algorithm: td3
    seed_offset: 26
    expected_sign: 0
    why: TD3 exactly as in the comparison, on the next 26 seeds (two identical configurations)
