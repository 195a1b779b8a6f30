"""The reaching environment (paper §4.1–4.4, Eq. 3–8) against hand computations, gymnasium's own checks and
gymnasium's SyncVectorEnv."""

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from replication.domain.env import ENV_ID, EnvConfig, ReachEnv, VectorReachEnv
from replication.domain.env.scripted import bang_bang_accelerations, rollout
from replication.domain.env.task import (
    STILL_MOVING,
    STOPPED_SHORT,
    SUCCESS,
    episode_outcome,
    integrate_joints,
    joint_velocity_reward,
    rewrite_episode_rewards,
    step_by_step_reward,
)
from replication.domain.kinematics import end_effector_position
from replication.domain.metrics import average_score, episode_summary, final_distance, final_joint_velocities


def run_episode(env, actions):
    out = []
    for a in actions:
        out.append(env.step(a))
        if out[-1][2] or out[-1][3]:
            break
    return out


def test_gymnasium_check_env_passes_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gymnasium.make(ENV_ID).unwrapped, skip_render_check=True)


def test_registered_with_gymnasium():
    env = gymnasium.make(ENV_ID, target_mode="per_episode")
    assert env.unwrapped.config.target_mode == "per_episode"
    obs, _ = env.reset(seed=3)
    assert obs.shape == (9,) and obs.dtype == np.float32
    vec = gymnasium.make_vec(ENV_ID, num_envs=3)
    assert isinstance(vec, VectorReachEnv) and vec.reset(seed=0)[0].shape == (3, 9)


def test_spaces_follow_the_paper():
    env = ReachEnv()
    assert env.action_space.shape == (3,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -0.5) and np.all(env.action_space.high == 0.5)
    assert env.observation_space.shape == (9,) and env.observation_space.dtype == np.float32


def test_observation_is_offset_velocities_angles_and_target_is_exposed():
    env = ReachEnv()
    obs, info = env.reset(seed=1)
    target = env.unwrapped.target
    np.testing.assert_allclose(obs[:3], end_effector_position(env.home) - target, atol=1e-6)
    np.testing.assert_array_equal(obs[3:6], 0.0)  # episodes start at rest
    np.testing.assert_allclose(obs[6:], env.config.home, atol=1e-6)
    obs, *_ = env.step(np.array([0.5, -0.5, 0.25], np.float32))
    np.testing.assert_allclose(obs[3:6], [0.05, -0.05, 0.025], atol=1e-7)
    np.testing.assert_allclose(obs[:3], end_effector_position(env.theta) - target, atol=1e-6)
    assert info["distance"] == pytest.approx(np.linalg.norm(end_effector_position(env.home) - target))


def test_constant_acceleration_from_rest_matches_closed_form():
    # θ_k = θ0 + ½·a·(k·t)², ω_k = a·k·t: Eq. 4–6 integrate constant acceleration exactly.
    a, dt, theta0 = np.array([0.4, -0.3, 0.1]), 0.1, np.array([0.0, -1.0, 1.0])
    theta, omega = theta0.copy(), np.zeros(3)
    env = ReachEnv(distance_tolerance=1e-9)
    env.reset(seed=0)
    for k in range(1, 21):
        theta, omega = integrate_joints(theta, omega, a, dt)
        np.testing.assert_allclose(theta, theta0 + 0.5 * a * (k * dt) ** 2, atol=1e-14)
        np.testing.assert_allclose(omega, a * k * dt, atol=1e-14)
        obs, *_ = env.step(a.astype(np.float32))
        np.testing.assert_allclose(obs[3:6], a * k * dt, atol=1e-6)
        np.testing.assert_allclose(obs[6:], np.array(env.config.home) + 0.5 * a * (k * dt) ** 2, atol=1e-6)


def test_actions_beyond_the_bound_are_clipped():
    a, b = ReachEnv(), ReachEnv()
    a.reset(seed=5), b.reset(seed=5)
    obs_a, r_a, *_ = a.step(np.array([3.0, -7.0, 0.2]))
    obs_b, r_b, *_ = b.step(np.array([0.5, -0.5, 0.2]))
    np.testing.assert_array_equal(obs_a, obs_b)
    assert r_a == r_b


@pytest.mark.parametrize(
    "bad, message",
    [
        ([0.1, math.nan, 0.0], "finite"),
        ([math.inf, 0, 0], "finite"),
        ([0.1, 0.2], r"shape \(3,\), got shape \(2,\)"),
        ("abc", "numbers"),
    ],
)
def test_bad_actions_raise(bad, message):
    env = ReachEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(bad)


def test_stepping_an_ended_episode_raises():
    env = ReachEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))


def test_seeding_fixes_targets_and_trajectories():
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, (20, 3)).astype(np.float32)
    first, second, other = ReachEnv(), ReachEnv(), ReachEnv()
    first.reset(seed=42), second.reset(seed=42), other.reset(seed=43)
    np.testing.assert_array_equal(first.target, second.target)
    assert not np.allclose(first.target, other.target)
    for x, y in zip(run_episode(first, actions), run_episode(second, actions), strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4]


def test_target_modes():
    fixed, moving = ReachEnv(), ReachEnv(target_mode="per_episode")
    fixed.reset(seed=7), moving.reset(seed=7)
    np.testing.assert_array_equal(fixed.target, moving.target)  # same draw from the same seed
    t_fixed, t_moving = fixed.target.copy(), moving.target.copy()
    fixed.reset(), moving.reset()
    np.testing.assert_array_equal(fixed.target, t_fixed)  # one target per run (§4.2)
    assert not np.allclose(moving.target, t_moving)  # a new one each episode (§4.3)


def test_targets_are_stoppable_and_away_from_home():
    env = ReachEnv(target_mode="per_episode")
    env.reset(seed=0)
    cfg = env.config
    assert cfg.max_target_offset == pytest.approx(0.5 * 0.5 * 2.0**2 / 4)
    for _ in range(200):
        env.reset()
        assert np.all(np.abs(env.target_offset) <= cfg.max_target_offset)
        np.testing.assert_allclose(env.target, end_effector_position(env.home + env.target_offset), atol=1e-12)
        assert np.linalg.norm(env.target - env.home_position) >= cfg.min_target_distance


def test_zero_actions_truncate_at_20_steps_stopped_short():
    env = ReachEnv()
    env.reset(seed=0)
    steps = run_episode(env, np.zeros((30, 3), np.float32))
    assert len(steps) == 20
    _, _, terminated, truncated, info = steps[-1]
    assert truncated and not terminated
    assert info["outcome"] == STOPPED_SHORT and info["T_stop"] == 20 and info["R_joint_vel"] == 0.0


def test_scripted_controller_reaches_case1_for_at_least_95_percent_of_targets():
    env = ReachEnv(target_mode="per_episode")
    env.reset(seed=2021)
    outcomes = []
    for _ in range(300):
        env.reset()
        records = rollout(env, bang_bang_accelerations(env.target_offset, env.config))
        outcomes.append(records[-1]["outcome"])
    rate = np.mean(np.array(outcomes) == SUCCESS)
    assert rate >= 0.95, f"scripted success rate {rate:.3f}"


def test_fig5_cases_from_scripted_rollouts():
    env = ReachEnv()
    env.reset(seed=11)
    success = rollout(env, bang_bang_accelerations(env.target_offset, env.config))
    assert success[-1]["outcome"] == SUCCESS and len(success) <= 20
    env.reset()
    passing = rollout(env, bang_bang_accelerations(env.target_offset, env.config, brake=False))
    assert passing[-1]["outcome"] == STILL_MOVING and len(passing) == 20
    env.reset()
    short = rollout(env, bang_bang_accelerations(env.target_offset, env.config, travel=0.3))
    assert short[-1]["outcome"] == STOPPED_SHORT and len(short) == 20


def test_reward_is_lambda4_times_step_by_step_reward():
    env = ReachEnv(step_reward_weight=2.5, progress_weight=4.0)
    _, info0 = env.reset(seed=3)
    _, reward, _, _, info = env.step(np.array([0.5, 0.5, 0.5], np.float32))
    d0, d1 = info0["distance"], info["distance"]
    assert info["r_step"] == pytest.approx(-d1 + 4.0 * (d0 - d1), abs=1e-15)
    assert reward == pytest.approx(2.5 * info["r_step"], abs=1e-15)
    assert info["r_distance"] + info["r_progress"] == pytest.approx(info["r_step"], abs=1e-15)


def test_step_by_step_reward_by_hand():
    assert step_by_step_reward(0.2, 0.3, 10.0) == pytest.approx(-0.2 + 1.0)
    np.testing.assert_allclose(step_by_step_reward(np.array([0.1, 0.4]), np.array([0.1, 0.3]), 2.0), [-0.1, -0.6])


def test_joint_velocity_reward_and_rewrite_on_a_hand_made_episode():
    # Eq. 7: −(1·0.1 + 2·0.2 + 3·0.3) / 3 = −1.4 / 3; Eq. 8 with λ5 = 2 adds 2·(−1.4/3) to every reward.
    rewards = np.array([-1.0, -2.0, -3.0])
    r_joint = joint_velocity_reward(np.array([0.1, -0.2, 0.3]), 3, (1.0, 2.0, 3.0))
    assert r_joint == pytest.approx(-1.4 / 3)
    rewritten = rewrite_episode_rewards(rewards, r_joint, 2.0)
    np.testing.assert_allclose(rewritten, rewards - 2.8 / 3)
    np.testing.assert_array_equal(rewards, [-1.0, -2.0, -3.0])  # input untouched
    assert average_score(rewritten) == pytest.approx(-2.0 - 2.8 / 3)
    batch = joint_velocity_reward(np.array([[0.1, -0.2, 0.3], [1.0, 0.0, 0.0]]), np.array([3, 10]), (1.0, 2.0, 3.0))
    np.testing.assert_allclose(batch, [-1.4 / 3, -0.1])


def test_episode_end_info_carries_eq7_of_the_final_velocities():
    env = ReachEnv(joint_velocity_weights=(1.0, 2.0, 3.0))
    env.reset(seed=4)
    steps = run_episode(env, np.full((20, 3), 0.3, np.float32))
    info = steps[-1][4]
    assert info["outcome"] == STILL_MOVING and info["T_stop"] == 20
    np.testing.assert_allclose(info["final_omega"], [0.6, 0.6, 0.6], atol=1e-6)
    assert info["R_joint_vel"] == pytest.approx(-(0.6 + 1.2 + 1.8) / 20, abs=1e-6)


def test_outcome_classification():
    distance = np.array([0.01, 0.5, 0.01, 0.5])
    omega = np.array([[0.0, 0.01, -0.02], [0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, -0.3, 0.0]])
    np.testing.assert_array_equal(
        episode_outcome(distance, omega, 0.02, 0.05), [SUCCESS, STOPPED_SHORT, STILL_MOVING, STILL_MOVING]
    )


def test_metrics():
    summary = episode_summary([-1.0, -3.0], [0.3, 0.1], [[0.1, 0.2, 0.3], [-0.01, 0.02, -0.03]], SUCCESS)
    assert summary["average_score"] == -2.0 and summary["final_distance"] == 0.1 and summary["steps"] == 2
    assert summary["omega_elbow"] == -0.03 and summary["abs_omega_elbow"] == 0.03 and summary["success"]
    _, absolute = final_joint_velocities([[0.5, -0.5, 0.0]])
    np.testing.assert_array_equal(absolute, [0.5, 0.5, 0.0])
    assert final_distance([0.4, 0.2]) == 0.2
    with pytest.raises(ValueError, match="non-empty"):
        average_score([])


def _mixed_actions(rng: np.random.Generator, reference, config: EnvConfig) -> np.ndarray:
    """Random actions, and each even sub-environment's own scripted controller, so that episodes end early too."""
    actions = rng.uniform(-0.6, 0.6, (reference.num_envs, 3))
    for i in range(0, reference.num_envs, 2):
        profile = bang_bang_accelerations(reference.envs[i].unwrapped.target_offset, config)
        k = reference.envs[i].unwrapped.steps
        if k < len(profile):
            actions[i] = profile[k]
    return actions


@pytest.mark.parametrize("target_mode", ["fixed", "per_episode"])
def test_vector_env_equals_gymnasium_sync_vector_env(target_mode):
    n = 5
    config = EnvConfig(target_mode=target_mode, distance_tolerance=0.06, stop_threshold=0.12)  # loose, so some succeed
    ours = VectorReachEnv(n, config)
    reference = gymnasium.vector.SyncVectorEnv([lambda: ReachEnv(config) for _ in range(n)])
    obs_a, _ = ours.reset(seed=9)
    obs_b, _ = reference.reset(seed=9)
    np.testing.assert_allclose(obs_a, obs_b, atol=1e-6)
    rng = np.random.default_rng(0)
    ended = terminated = 0
    for _ in range(70):
        actions = _mixed_actions(rng, reference, config)
        a = ours.step(actions)
        b = reference.step(actions)
        np.testing.assert_allclose(a[0], b[0], atol=1e-6)
        np.testing.assert_allclose(a[1], b[1], atol=1e-12)
        np.testing.assert_array_equal(a[2], b[2])
        np.testing.assert_array_equal(a[3], b[3])
        np.testing.assert_allclose(a[4]["distance"], b[4]["distance"], atol=1e-12)
        if "outcome" in b[4]:
            np.testing.assert_array_equal(a[4]["_outcome"], b[4]["_outcome"])
            np.testing.assert_array_equal(a[4]["outcome"][a[4]["_outcome"]], b[4]["outcome"][b[4]["_outcome"]])
            np.testing.assert_allclose(
                a[4]["R_joint_vel"][a[4]["_outcome"]], b[4]["R_joint_vel"][b[4]["_outcome"]], atol=1e-12
            )
            ended += a[4]["_outcome"].sum()
        terminated += a[2].sum()
    np.testing.assert_allclose(ours.target, [e.unwrapped.target for e in reference.envs], atol=1e-12)
    assert ended >= n and 0 < terminated < ended  # episodes both terminated and truncated, then autoreset


def test_config_validation_names_the_field():
    with pytest.raises(ValueError, match=r"target_mode must be one of.*'sometimes'"):
        EnvConfig(target_mode="sometimes")
    with pytest.raises(ValueError, match="stop_threshold must be a positive finite number, got -1"):
        EnvConfig(stop_threshold=-1)
    with pytest.raises(ValueError, match="home must be 3 finite numbers"):
        EnvConfig(home=(0.0, 1.0))
    with pytest.raises(ValueError, match="dh must be one of"):
        EnvConfig(dh="ur10")
    assert EnvConfig(home=[0, -1, 1]).home == (0.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="num_envs"):
        VectorReachEnv(0)


def test_extreme_actions_stay_inside_the_observation_space():
    env = ReachEnv()
    env.reset(seed=0)
    for sign in (1, -1):
        env.reset()
        for obs, *_ in run_episode(env, np.full((20, 3), 0.5 * sign, np.float32)):
            assert env.observation_space.contains(obs)


@pytest.mark.parametrize("target_mode", ["fixed", "per_episode"])
def test_same_step_autoreset_equals_gymnasium_and_keeps_every_env_in_step(target_mode):
    """SAME_STEP (the batched trainer's mode): an ended sub-environment restarts within the step, its last
    observation in info["final_obs"], exactly as gymnasium's SyncVectorEnv in that mode."""
    n = 4
    config = EnvConfig(target_mode=target_mode, distance_tolerance=0.06, stop_threshold=0.12)
    ours = VectorReachEnv(n, config, autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP)
    reference = gymnasium.vector.SyncVectorEnv(
        [lambda: ReachEnv(config) for _ in range(n)], autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP
    )
    seeds = [11, 3, 8, 5]
    obs_a, _ = ours.reset(seed=seeds)
    obs_b, _ = reference.reset(seed=seeds)
    np.testing.assert_allclose(obs_a, obs_b, atol=1e-6)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(90):
        actions = _mixed_actions(rng, reference, config)
        a, b = ours.step(actions), reference.step(actions)
        np.testing.assert_allclose(a[0], b[0], atol=1e-6)
        np.testing.assert_allclose(a[1], b[1], atol=1e-12)
        np.testing.assert_array_equal(a[2] | a[3], b[2] | b[3])
        done = a[2] | a[3]
        for i in np.flatnonzero(done):
            np.testing.assert_allclose(a[4]["final_obs"][i], b[4]["final_obs"][i], atol=1e-6)
            assert a[4]["outcome"][i] == b[4]["final_info"]["outcome"][i]
            np.testing.assert_allclose(a[4]["final_omega"][i], b[4]["final_info"]["final_omega"][i], atol=1e-12)
        ended += done.sum()
    assert ended >= n


def test_a_sub_environments_state_restores_mid_episode():
    config = EnvConfig(target_mode="per_episode")
    mode = gymnasium.vector.AutoresetMode.SAME_STEP
    env = VectorReachEnv(3, config, autoreset_mode=mode)
    env.reset(seed=[1, 2, 3])
    rng = np.random.default_rng(0)
    for _ in range(27):
        env.step(rng.uniform(-0.5, 0.5, (3, 3)))
    saved = env.env_state(1)
    other = VectorReachEnv(2, config, autoreset_mode=mode)
    other.reset(seed=[7, 8])
    other.set_env_state(0, saved)
    np.testing.assert_array_equal(other.observations()[0], env.observations()[1])
    for _ in range(45):  # through episode ends: the restored random stream draws the same targets
        actions = rng.uniform(-0.5, 0.5, (3, 3))
        a, b = env.step(actions), other.step(actions[1:])
        np.testing.assert_array_equal(a[0][1], b[0][0])
        assert a[1][1] == b[1][0]


def test_a_poses_kinematics_do_not_depend_on_its_batch():
    """A pose's batched FK is bitwise the same in a batch of any size, first or last (the tail of a
    vectorised loop included), so that a seed's environment does not depend on its batch."""
    from replication.domain.kinematics import forward_kinematics

    q = np.random.default_rng(2).uniform(-np.pi, np.pi, (200, 6))
    for size in (2, 7, 15, 16, 17, 31, 33, 63, 64, 65, 100, 200):
        batch = forward_kinematics(q[:size])
        for i in (0, size - 1):
            np.testing.assert_array_equal(batch[i], forward_kinematics(q[i : i + 2])[0])


def test_without_early_termination_a_reached_target_is_held_to_step_20_and_judged_there():
    env = ReachEnv(terminate_on_success=False)
    env.reset(seed=11)
    records = rollout(env, bang_bang_accelerations(env.target_offset, env.config))
    assert len(records) == 20 and records[-1]["T_stop"] == 20  # the same plan ends by step ≤ 20 with termination
    assert records[-1]["outcome"] == SUCCESS
    assert records[-1]["R_joint_vel"] == pytest.approx(0.0, abs=1e-12)  # held at rest after the brake
    early = ReachEnv()
    early.reset(seed=11)
    assert len(rollout(early, bang_bang_accelerations(early.target_offset, early.config))) < 20


@pytest.mark.parametrize("terminate", [True, False])
def test_vector_env_follows_terminate_on_success(terminate):
    config = EnvConfig(terminate_on_success=terminate, distance_tolerance=0.06, stop_threshold=0.12)
    ours = VectorReachEnv(4, config)
    reference = gymnasium.vector.SyncVectorEnv([lambda: ReachEnv(config) for _ in range(4)])
    ours.reset(seed=3)
    reference.reset(seed=3)
    rng = np.random.default_rng(1)
    terminated = 0
    for _ in range(45):
        actions = _mixed_actions(rng, reference, config)
        a, b = ours.step(actions), reference.step(actions)
        np.testing.assert_array_equal(a[2], b[2])
        np.testing.assert_array_equal(a[3], b[3])
        terminated += a[2].sum()
    assert (terminated > 0) == terminate


def test_terminate_on_success_must_be_a_bool():
    with pytest.raises(ValueError, match="terminate_on_success must be true or false, got 'no'"):
        EnvConfig(terminate_on_success="no")


def test_a_bad_target_offset_option_is_named_as_such():
    with pytest.raises(ValueError, match=r"options\['target_offset'\] must be finite, got \[nan, 0.0, 0.0\]"):
        ReachEnv().reset(seed=0, options={"target_offset": [float("nan"), 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"options\['target_offset'\] must have shape \(2, 3\)"):
        VectorReachEnv(2).reset(seed=0, options={"target_offset": [0.0, 0.0, 0.0]})
