# The second confirmatory study's pre-registration (issue 30): every decision made before any of its
# runs, committed first (git log of this file, then of data/confirmatory_second/). The first study's
# plan (data/confirmatory/preregistration.yaml) and its results stay as they are. `replicate confirm
# --preregistration data/confirmatory_second/preregistration.yaml` trains what this file says; the
# analysis judges by it and prints anything it does that this file does not say as a deviation.
# Read by replication.experiments.preregistration.

question: >-
  In the paper-like task, with TD3 retuned and ATRTD3's constants tuned on that TD3, does ATRTD3
  (TD3 with rebirth, tetanic stimulation and amnesia) reach a rolling 50% Case-1 share in fewer
  episodes than TD3, and end more of its late training episodes reached and stopped, paired by seed,
  each by at least its smallest effect of interest; or is any difference smaller than that?

# where and how: the tuning's setting (64-64, 5,000 episodes, a new target every episode, 20-step
# episodes, critics seeing scaled actions), the second tuning round's constants: TD3's retuned
# learning rates and noise, and ATRTD3's T, kappa, tau_a, k and rebirth threshold searched on them
# (the same 12 trials x 4 seeds for each), so that ATRTD3 vs TD3 differs by its mechanisms only, at
# constants that were searched together.
setting: td3_64_scaled
constants: second_round
algorithms: [atrtd3, td3]
runs_dir: data/confirmatory_second

# the seeds: the next of the confirmatory block after the first study's (301-352), disjoint from
# every seed the readings, the pilot, the held-out comparison, the tuning and the calibration used.
# TD3 trains anew on them: the first study's 52 TD3 runs are at the first round's constants, which
# the second round replaced (its best, trial 7, differs), so they are another configuration; and new
# seeds keep the two studies independent.
seeds: {first: 353, count: 42}

primary: [atrtd3, td3]
endpoints:
  # two primaries under Holm. Speed, the paper's headline ("converges faster"): the episode at which
  # the rolling 100-episode Case-1 share first reaches 50%, a run that never does counting as the
  # horizon (5,000): a restricted time, lower is better. Chosen over the area under the Case-1 curve,
  # which mixes speed with the level reached (the late share below measures the level); 50% because
  # most runs of both reach it (90%: most TD3 seeds never do, so it would compare horizons). Smallest
  # effect of interest 750 episodes, 15% of the horizon (the first plan's).
  restricted_episodes_to_50: {smallest_effect: 750, margin: 750}
  # the late-window Case-1 share (last 10% of training), higher is better: the tuning's objective
  # and the first study's primary. Smallest effect of interest 0.15 (the first plan's: between the
  # smallest relative improvements the paper reports for ATRTD3, 15.90% and 25.27%, of TD3's 0.66).
  late_success: {smallest_effect: 0.15, margin: 0.15}

secondary: []
secondary_endpoints:
  # the greedy policy on held-out targets (no exploration noise, no amnesia): the late evaluations'
  # Case-1 share (10 evaluations of 10 targets from episode 4,500); 0.15, as the late share
  greedy_success: {smallest_effect: 0.15, margin: 0.15}
  # the collapse rate: a run ending more than 0.2 below its best 500-episode window (the first study:
  # 8 of 26 ATRTD3 seeds, 3 of 26 TD3). The paired test of 0/1 outcomes is a sign test of the seeds
  # where exactly one collapsed; 0.2, a fifth of the seeds
  collapsed: {smallest_effect: 0.2, margin: 0.2}

alpha: 0.05
superiority: one-sided  # each primary decided by a one-sided signed-rank test toward its better direction, Holm over the two
ties: rounded  # differences rounded to 9 decimals before ranking: equal k/500 share differences tie exactly
corrections:
  primary: holm  # over the two primaries (the one-sided tests, and the two-sided ones beside them)
  secondary: benjamini-hochberg  # over the secondary tests
resamples: 10000  # paired bootstrap (BCa) of the mean per-seed difference

# how each test is decided, before the data are in. The unit is the seed: d_i = x_i - y_i, runs of one
# seed sharing the target sequence, the initial weights and the warm-up data.
decisions:
  test: >-
    each primary: a one-sided Wilcoxon signed-rank test of the per-seed differences toward the
    endpoint's better direction (ATRTD3 fewer episodes to 50%; ATRTD3 more late successes), Holm over
    the two; beside it the two-sided test (scipy.stats.wilcoxon, its default method), Holm over the two
  difference: >-
    "better" when the one-sided test's Holm-adjusted p-value is below alpha; "worse" when the
    two-sided test's is and the mean difference points the worse way; reported with the paired BCa
    interval, P(x better than y) over seed pairs and the IQMs
  equivalence: >-
    TOST (two one-sided t-tests) of the mean difference against -margin and +margin, both below
    alpha; then "no effect as large as the margin"
  otherwise: >-
    neither; then "inconclusive at this size", never "no difference"
  ties: >-
    the per-seed differences rounded to 9 decimals before the signed-rank tests (a share's difference
    is a multiple of 1/500 and a time's an integer; floating-point noise, near 1e-16, would break true
    ties); zero differences dropped (zero_method "wilcox"), scipy's default method then choosing
    between the exact and the normal distribution
  censoring: >-
    a run that never reaches the rolling 50% share counts as the horizon (5,000 episodes): a
    restricted time, compared as the others
  horizon: >-
    5,000 episodes, the first study's and the tuning's: both algorithms' constants were searched at
    this length, and at another their tuned values are untested; the first study's collapse came
    after episode 3,500, inside it, where the late window and the collapse rate read it. TD3's
    500-episode medians still rose at 5,000 (0.58, 0.605, 0.63 over the last three windows): the study
    compares the algorithms at this budget, not at convergence. 7,500 episodes would cost 1.5 times
    as much and leave the tuning's length.
  stability: >-
    each interval and verdict recomputed over 20 other bootstrap streams; the share of streams that
    agree is reported
  controls: >-
    the positive control is detected when its two-sided test rejects at alpha on each primary,
    pointing the expected way (worse: fewer late successes, more episodes to 50%); the negative
    control passes when neither of its tests rejects. Each control is compared with the comparison's
    TD3, the positive on the same seeds, the negative paired by position (seed 395 with 353, 396 with
    354, ...). A failed control is reported beside the verdicts and qualifies them.
  exclusions: >-
    none; every run counts. A run that fails is retrained with its seed (training is deterministic)
  logs: >-
    compact episode logs (RunConfig.log_format, which changes no number); replicate confirm sets it
  deviations: >-
    anything the analysis does that this file does not say is printed as a deviation, with why
  first_study: >-
    the first study's plan and results stay as they are; this study decides where its design is
    better (two primaries, both powered on the first study's own spread, a calibrated positive
    control, constants searched together), and the first is reported beside it

# the power analysis, on the first study's own per-seed differences ATRTD3 - TD3 (its comparison arm,
# seeds 301-326; SD 0.337 of the late share, 1,413 episodes to 50%; their correlation -0.34): both
# endpoints drawn jointly n seeds at a time, each centred and shifted to its smallest effect in its
# better direction (late share +0.15, episodes -750), each simulated study tested as above (the
# one-sided tests under Holm, ties rounded); the share of 20,000 simulated studies in which each
# primary rejects (replication.analysis.confirmatory.seeds_for_primaries_power, simulation seed 0).
# seeds.count is the smallest n at which both reach the target (the loader checks it; a test
# recomputes the table from the committed runs). Monte-Carlo error at 42: +-0.003 (0.8105 +- 0.0028
# for the late share; 41 gives 0.7985). Both rejecting together: 0.80 at 42.
power:
  target: 0.8
  basis: {study: confirmatory, setting: comparison, pair: [atrtd3, td3], endpoints: [restricted_episodes_to_50, late_success]}
  simulations: 20000
  seed: 0
  table:
    36: {restricted_episodes_to_50: 0.9659, late_success: 0.7478, all: 0.7342}
    37: {restricted_episodes_to_50: 0.9684, late_success: 0.7583, all: 0.74595}
    38: {restricted_episodes_to_50: 0.9732, late_success: 0.76885, all: 0.7581}
    39: {restricted_episodes_to_50: 0.9742, late_success: 0.7837, all: 0.77365}
    40: {restricted_episodes_to_50: 0.97905, late_success: 0.7853, all: 0.7771}
    41: {restricted_episodes_to_50: 0.9817, late_success: 0.7985, all: 0.791}
    42: {restricted_episodes_to_50: 0.9831, late_success: 0.8105, all: 0.80355}

controls:
  positive_control:
    # TD3 with its learning rates moved 75% of the way (log space) from its second-round tuned values
    # towards the defaults (actor 2.40e-3 -> 5.04e-4, critic 1.47e-3 -> 4.46e-4), its noise as tuned:
    # of the calibration's three handicaps (replicate calibrate, seeds 131-138, data/calibration),
    # the one whose mean effect on the late share lies nearest -0.15, the rule declared before the
    # calibration ran. Measured there against TD3's base, seed by seed (8 seeds, exploratory): late
    # share -0.096 (SD 0.27; 5 of 8 seeds worse), episodes to 50% +1,840 (SD 1,319; 8 of 8 slower).
    # Expected at 42 seeds (resampling those differences): detected on speed (power 1.00); on the late
    # share, where its effect is below the smallest effect of interest, in about 64% of studies (0.64).
    # It passes only if detected on both, as decisions.controls says; each outcome is reported.
    algorithm: td3
    set: {agent.actor_lr: 0.0005043459806314189, agent.critic_lr: 0.0004461050680580174}
    expected_sign: -1
    why: TD3 with its learning rates 75% of the way (log space) from tuned to the defaults (a handicap calibrated first)
  negative_control:
    # TD3 as in the comparison on the next 42 seeds (395-436), paired by position: two identical
    # configurations. Expected: no difference detected.
    algorithm: td3
    seed_offset: 42
    expected_sign: 0
    why: TD3 exactly as in the comparison, on the next 42 seeds (two identical configurations)
