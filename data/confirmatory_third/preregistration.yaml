# The third (deciding) confirmatory study's pre-registration (issue 42): every decision made before any
# of its runs, committed first (git log of this file, then of data/confirmatory_third/). The two
# earlier plans and their results stay as they are. It is group-sequential: `replicate confirm
# --preregistration data/confirmatory_third/preregistration.yaml --look K` trains look K (every arm's
# first looks.seeds[K-1] seeds), and look K+1 is trained only where the reading of look K says the
# study goes on. Read by replication.experiments.preregistration; judged look by look by
# replication.analysis.deciding.sequential_reading, its secondaries by deciding.secondary_tests.

question: >-
  On the base where TD3 at the TD3 reference's hyperparameters learns the paper-like task (256-256
  networks, the critics on actions scaled to [-1, 1]), with each algorithm at its third-round
  best or at its defaults, whichever scored higher on seeds no search saw, does ATRTD3 end more of its
  late training episodes reached and stopped than TD3, and reach more of them over the first half of
  training, paired by seed; or is each difference smaller than its margin, the smallest effect of
  interest?

# where and how: the base the base pilot accepted (td3_256_scaled: at most 1 collapse in 16 seeds and
# a median greedy late success of at least 0.8; 0 and 0.82 there), 5,000 episodes (the pilot's
# horizon: TD3's curve still rises there, so the late share reads a curve not yet level), the
# constants `replicate held-out --round third --export` kept (replication/experiments/deciding.json).
setting: td3_256_scaled
constants: deciding
algorithms: [atrtd3, td3]
runs_dir: data/confirmatory_third

# the seeds: the confirmatory block after the second study's (353-436), disjoint from every seed a
# reading, the pilots, the held-out comparisons, the tunings and the calibrations used. Both
# algorithms train anew on them. A look trains the first seeds: 437-450, then 451-457, then 458-464.
seeds: {first: 437, count: 28}

primary: [atrtd3, td3]
endpoints:
  # the late-window Case-1 share (the last 10% of training), higher is better. Margin: the paper's
  # smaller late-stage claim, 15.90% (Fig. 11), of TD3's mean late share in the base pilot (0.7895
  # over its 16 seeds): 0.1255. The smallest effect of interest is the margin.
  late_success: {smallest_effect: 0.12553050000000002, margin: 0.12553050000000002}
  # learning speed as the Case-1 share over the first half of training (episodes 1-2,500), higher is
  # better. Chosen before the runs over the time to a rolling 50% share because it is the less noisy
  # against a 25% improvement in the base pilot (SD over seeds 0.96 such improvements, against 1.12
  # for the log time; replication.analysis.deciding.speed_noise). Margin: 25% of TD3's mean there
  # (0.3655): 0.0914. The paper claims faster convergence but gives no number: 25% is ours.
  early_success: {smallest_effect: 0.0913625, margin: 0.0913625}
looks:
  seeds: [14, 21, 28]
  spending: lan-demets-obrien-fleming
  alpha_per_primary: 0.0125

secondary: []
secondary_endpoints:
  # each read once, at the look the study stops at, by a two-sided test at alpha (Wilcoxon's
  # signed-rank; McNemar's exact test for the collapse rate), Benjamini-Hochberg over them, beside
  # TOST against its margin: a claim's percentage of TD3's base-pilot mean
  # (replication.analysis.deciding.secondary_margins). Descriptive of the seeds trained: not adjusted
  # for the stop, which the primaries and the control alone choose.
  # the late greedy success (10 evaluations of 10 held-out targets from episode 4,500, no noise):
  # 15.90% of TD3's 0.791
  greedy_success: {smallest_effect: 0.125709375, margin: 0.125709375}
  # the collapse rate (a run ending more than 0.2 below its best 500-episode window): a fifth of the
  # seeds, as both earlier plans; McNemar's exact test of the seeds where only one collapsed
  collapsed: {smallest_effect: 0.2, margin: 0.2}
  # the late window's mean final distance (m), lower is better: 15.90% of TD3's 0.01124 m
  late_final_distance: {smallest_effect: 0.0017875798305562502, margin: 0.0017875798305562502}
  # the late window's mean average score, higher is better: the paper's Fig. 9 claim, +49.89%, of
  # TD3's 0.003596; also read as ATRTD3's relative improvement of its mean over TD3's, with its
  # bootstrap interval, against +49.89% (deciding.fig9_readings)
  late_score: {smallest_effect: 0.0017942833421058376, margin: 0.0017942833421058376}
  # the late window's variance of the final distance (m^2), lower is better: the Fig. 9 stability
  # claim, +89.27%, of TD3's 3.819e-05; also read against +89.27% as late_score is
  late_distance_variance: {smallest_effect: 3.408979135820363e-05, margin: 3.408979135820363e-05}

alpha: 0.025
superiority: one-sided
ties: rounded
corrections:
  primary: bonferroni
  secondary: benjamini-hochberg
resamples: 10000

decisions:
  test: >-
    the unit is the seed: d_i = ATRTD3 - TD3 on seed i (the runs of a seed share the target sequence,
    the initial weights and the warm-up data). At each look whose runs are all complete, each primary
    still open is decided by its own one-sided tests at that look's nominal alpha (the Lan-DeMets
    spending function of O'Brien-Fleming type spending 0.0125 per primary over the looks at
    information fractions 1/2, 3/4, 1: 0.00041, 0.0038, 0.011; Bonferroni over the two primaries
    makes the family's 0.025): superior when the one-sided Wilcoxon signed-rank test toward its better
    direction rejects; inferior when the one toward its worse direction does; equivalent when both
    one-sided signed-rank tests of d + margin > 0 and d - margin < 0 reject; else open. A decided
    primary stays decided (replication.analysis.sequential.sequential_decisions)
  stopping: >-
    the study stops at the first look at which both primaries and the positive control's late share
    are decided (replication.analysis.sequential.stop_with_control), or at its last look, where a
    primary still open is inconclusive ("inconclusive at this size", never "no difference"). Look
    K+1 is trained only where the reading of look K says the study goes on; a look trained past the
    stop is a deviation, reported, and changes no decision
  estimates: >-
    each primary's mean paired difference over the seeds read, with its 95% BCa interval, at the
    stopping look: descriptive, not adjusted for the sequential stop (the decisions are)
  ties: >-
    the per-seed differences rounded to 9 decimals before ranking (a share's difference is a multiple
    of 1/500 or 1/2,500); zero differences dropped; the exact signed-rank law (up to 50 seeds), in the
    design's simulations and in the reading alike (replication.analysis.sequential.look_decisions),
    approximate where the remaining differences tie
  controls: >-
    the positive control (below) is read by the same rule on the same seeds: TD3 as in the
    comparison against TD3 with its handicap, at the same looks and thresholds; it is detected when
    TD3 is decided superior to its handicap on the late share (the endpoint the handicap was
    calibrated on), and the first half's share is reported beside. A control not detected qualifies
    every verdict. The negative control is dropped: it passed in both earlier studies (no false alarm
    on 26 and on 42 seeds), and its runs would cost a third of the study
  exclusions: >-
    none; every run counts. A run that fails is retrained with its seed (training is deterministic);
    a resumed run is listed by its manifest's sessions
  logs: >-
    compact episode logs (RunConfig.log_format, which changes no number); replicate confirm sets it
  ceiling: >-
    TD3 at its kept constants (third_round) had a mean late share of 0.896 on the held-out seeds
    145-150: a gain of the late margin (0.126) would take ATRTD3 past the share's ceiling of 1, and
    the paper's +15.90% is out of reach there. The late share's superiority is still tested (d > 0),
    and its equivalence says in effect that ATRTD3 is not worse by more than the margin: the reading
    marks it so where TD3's mean late share in the study leaves less than the margin below 1
    (replication.publish.third_study.ThirdStudy.late_gain_reachable). Declared now, before any run
  size: >-
    seeds.count is the declared rule's (the power table, on TD3's 16 base-pilot seeds): 28.
    Resampling the compared arm from ATRTD3's own six held-out seeds instead (the power's
    sensitivity atrtd3_spread) leaves the first half's equivalence at 0.62 at this size, below the
    0.8 target (0.82 at 36 seeds). We keep the declared rule: six seeds give a rough SD (ATRTD3's
    first-half SD there, 0.121, against TD3's 0.088 on its 16 pilot seeds: a variance ratio of 1.88,
    which an F test with 5 and 15 degrees of freedom puts at p = 0.16), and 36 seeds would add 24
    runs to a study already past the issue's budget (see cost). The reader is told: if ATRTD3's
    first-half spread is as wide as those six seeds show, a first-half primary left open at the last
    look is the likelier outcome, and it is read "inconclusive at this size", never "no difference"
  horizon: >-
    5,000 episodes, the base pilot's and the tuning's: TD3's median share over a 500-episode window
    still rises there on this base (0.28 at 1,000, 0.62 at 3,000, 0.81 at 5,000 over its 16 pilot
    seeds, +0.031 over the last 1,000): the study compares the algorithms at this budget, not at
    convergence
  diagnostics: >-
    after the study, `replicate diagnose` weight norms for a few of its ATRTD3 seeds (exploratory), to
    show whether tetanic stimulation's compounding growth (8 to 22,438 at 64-64) persists at 256-256;
    and one resumed run, if any, retrained uninterrupted and compared byte for byte
  cost: >-
    at most 3 arms (ATRTD3, TD3, the positive control) x 28 seeds = 84 runs of 5,000 episodes at
    256-256, about 14.3 core-minutes each (the mean of the 24 held-out and calibration runs trained
    in one session, each batch's wall time over its seeds, on one core of an AMD EPYC): about 20
    core-hours, about 10 hours on 2 cores; the design's expected seeds per arm give about 78 runs
    under an effect of the margins and 82 under none. Compact logs take about 150 KiB a run: 12.3 MB
    at most. The issue's budget is about 40 core-hours in all; by a rough count from the manifests
    (each run's wall time over its batch), about 31 went into the base pilot, the tunings, the
    held-out re-evaluation and the calibration, so the study takes the issue to about 51 core-hours
    at most, over the budget: we spend it rather than cut the size below the declared rule
  earlier_studies: >-
    the first two plans and their results stay as they are; both ran on a base where TD3 itself
    collapses on many seeds (17 of 42 in the second), so they could not tell "ATRTD3 does not help"
    from "both are stuck". This study decides; the earlier ones are reported as what they were
  deviations: >-
    anything the analysis does that this file does not say is printed as a deviation, with why

# the power analysis (replication.analysis.deciding.design_table): TD3's 16 base-pilot seeds on
# td3_256_scaled (data/pilot), both primaries drawn jointly per seed, the two arms independently (the
# pairing by seed should narrow the differences, so the power is if anything understated), 20,000
# simulated studies per size and true effect, simulation seed 0 (seed 1 for no effect): "superiority"
# is the share declaring the primary superior when the true effect is both margins, "equivalence"
# the share declaring it equivalent when there is none, both by the sequential rule above with the
# control in it; "positive_control" the share detecting the control planted at the late share's
# margin under each. The effect shifts each drawn late share by the margin without clipping at 1: 6
# of the 16 pilot seeds (up to 0.946) then pass the ceiling, so the superiority power on the late share
# is somewhat optimistic. seeds.count is the smallest of 24, 28, 32, 36, 40 at which every one of these
# reaches 0.8 (deciding.planned_seeds; "all", both primaries together, is reported, not the
# criterion). A test recomputes these rows from the committed pilot.
power:
  target: 0.8
  basis: {study: base_pilot, setting: td3_256_scaled, endpoints: [late_success, early_success]}
  simulations: 20000
  seed: 0
  table:
    24:
      late_success: {superiority: 0.8538, equivalence: 0.71845}
      early_success: {superiority: 0.8761, equivalence: 0.75175}
      all: {superiority: 0.78605, equivalence: 0.58145}
      positive_control: {at_margin: 0.8581, at_none: 0.85725}
    28:
      late_success: {superiority: 0.9149, equivalence: 0.8329}
      early_success: {superiority: 0.92635, equivalence: 0.8521}
      all: {superiority: 0.8689, equivalence: 0.7395}
      positive_control: {at_margin: 0.91955, at_none: 0.92025}
  # two sensitivities at the planned size, not the criterion: the compared arm resampled from ATRTD3's
  # own held-out seeds at its kept constants (145-150, moved to TD3's pilot means;
  # calibration.load_held_out_kept, deciding.design_table(other=); six seeds resampled understate a
  # spread, so it is a rough figure), and the shifted arm's shares clipped at 1 (design_table(ceiling=))
  sensitivity:
    atrtd3_spread:
      basis: the compared arm resampled from ATRTD3's six held-out seeds at its kept constants, moved to TD3's pilot means
      table:
        28:
          late_success: {superiority: 0.9887, equivalence: 0.9678}
          early_success: {superiority: 0.82465, equivalence: 0.6239}
          all: {superiority: 0.8201, equivalence: 0.6099}
          positive_control: {at_margin: 0.91955, at_none: 0.92025}
        36:
          late_success: {superiority: 0.996, equivalence: 0.9841}
          early_success: {superiority: 0.9179, equivalence: 0.82325}
          all: {superiority: 0.91575, equivalence: 0.81335}
          positive_control: {at_margin: 0.9711, at_none: 0.97105}
    ceiling:
      basis: the compared arm's shifted draws clipped at 1, the shares' ceiling
      table:
        28:
          late_success: {superiority: 0.8751, equivalence: 0.8329}
          early_success: {superiority: 0.92635, equivalence: 0.8521}
          all: {superiority: 0.83705, equivalence: 0.7395}
          positive_control: {at_margin: 0.91955, at_none: 0.92025}

controls:
  positive_control:
    algorithm: td3
    set: {agent.actor_lr: 0.0003448115518962866, agent.critic_lr: 0.00030574963822277385}
    expected_sign: -1
    why: >-
      TD3 at the deciding constants with both learning rates multiplied by 0.5: of the
      calibration's handicaps (replicate calibrate --round third; seeds 145-150), the one whose mean
      effect on the late share (-0.096) lies nearest the smallest effect of interest, -0.126
  negative_control:
    dropped: it passed in both earlier studies (no false alarm on 26 and on 42 seeds)
