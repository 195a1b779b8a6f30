"""The DH model (paper §4.3, Table 1, Eq. 1–2) against an independent product, published values and calculus."""

import math

import numpy as np
import pytest
import sympy as sp

from replication.domain.kinematics import (
    PAPER_TABLE1,
    THETA,
    UR5_CB3,
    UR5_CHECK_POSES,
    arm_position_jacobian,
    dh_table_by_name,
    dh_table_frame,
    end_effector_position,
    end_effector_transform,
    forward_kinematics,
    forward_kinematics_locked_wrist,
    link_transforms,
    numeric_dh_product,
    position_jacobian,
    verify_model,
)

TABLES = [PAPER_TABLE1, UR5_CB3]


@pytest.fixture(scope="module")
def poses():
    return np.random.default_rng(2021).uniform(-2 * np.pi, 2 * np.pi, size=(500, 6))


@pytest.mark.parametrize("dh", TABLES, ids=lambda t: t.name)
def test_generated_model_equals_independent_product_of_eq1_matrices(dh, poses):
    batched = forward_kinematics(poses, dh)
    reference = np.stack([numeric_dh_product(q, dh) for q in poses])
    assert np.abs(batched - reference).max() <= 1e-12
    for q, ref in zip(poses[:50], reference[:50], strict=True):
        assert np.abs(forward_kinematics(q, dh) - ref).max() <= 1e-12


@pytest.mark.parametrize("q, position, rotation", UR5_CHECK_POSES)
def test_manufacturer_check_values(q, position, rotation):
    transform = forward_kinematics(q, UR5_CB3)
    np.testing.assert_allclose(transform[:3, 3], position, atol=1e-9)
    if rotation is not None:
        np.testing.assert_allclose(transform[:3, :3], rotation, atol=1e-12)


@pytest.mark.parametrize("dh", TABLES, ids=lambda t: t.name)
def test_home_position_in_closed_form(dh):
    # At q = 0 the arm is stretched along x: p = (a2 + a3, −(d4 + d6), d1 − d5), by hand from Eq. 1.
    a, d = dh.a, dh.d
    expected = (a[1] + a[2], -(d[3] + d[5]), d[0] - d[4])
    np.testing.assert_allclose(forward_kinematics(np.zeros(6), dh)[:3, 3], expected, atol=1e-15)


def test_paper_table_is_the_manufacturer_table_to_4_digits():
    # Within half a unit of the 4th decimal (the paper rounds 0.10915 up but 0.09465 down).
    for paper, exact in zip(PAPER_TABLE1.joints, UR5_CB3.joints, strict=True):
        assert paper.name == exact.name and paper.alpha == exact.alpha
        assert abs(paper.a - exact.a) <= 5e-5 + 1e-12 and abs(paper.d - exact.d) <= 5e-5 + 1e-12


def test_table1_frame_keeps_the_paper_layout():
    frame = dh_table_frame(PAPER_TABLE1, paper_labels=True)
    assert list(frame.columns) == ["alpha", "d", "alpha", "theta"]  # the paper's mislabelled header
    assert frame.iloc[:, 0].tolist() == [0.0, -0.4250, -0.3923, 0.0, 0.0, 0.0]
    assert frame["d"].tolist() == [0.0892, 0.0, 0.0, 0.1092, 0.0946, 0.0823]
    assert frame.iloc[:, 2].tolist() == ["pi/2", "0", "0", "pi/2", "-pi/2", "0"]


def test_symbolic_link_transform_is_eq1_with_exact_twist():
    a1 = link_transforms(PAPER_TABLE1)[0]  # α1 = π/2: cos α = 0, sin α = 1 exactly
    c, s = sp.cos(THETA[0]), sp.sin(THETA[0])
    expected = sp.Matrix([[c, 0, s, 0], [s, 0, -c, 0], [0, 1, 0, sp.Rational("0.0892")], [0, 0, 0, 1]])
    assert sp.simplify(a1 - expected) == sp.zeros(4, 4)


def test_symbolic_end_effector_transform_is_simplified_and_exact():
    t06 = end_effector_transform(PAPER_TABLE1)
    assert t06.free_symbols <= set(THETA)
    assert list(t06[3, :]) == [0, 0, 0, 1]
    assert not t06.atoms(sp.Float)  # exact numbers only: no 6e-17 leftovers of cos(π/2)
    unsimplified = sp.Matrix.eye(4)
    for link in link_transforms(PAPER_TABLE1):
        unsimplified *= link
    assert sp.count_ops(t06) < sp.count_ops(unsimplified) / 2


@pytest.mark.parametrize("dh", TABLES, ids=lambda t: t.name)
def test_rotation_block_is_a_proper_rotation(dh, poses):
    rotations = forward_kinematics(poses, dh)[:, :3, :3]
    np.testing.assert_allclose(
        rotations @ np.swapaxes(rotations, -1, -2), np.broadcast_to(np.eye(3), rotations.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-12)


@pytest.mark.parametrize("dh", TABLES, ids=lambda t: t.name)
def test_position_jacobian_matches_central_differences(dh, poses):
    h = 1e-6
    for q in poses[:40]:
        numeric = np.empty((3, 6))
        for k in range(6):
            step = np.zeros(6)
            step[k] = h
            numeric[:, k] = (forward_kinematics(q + step, dh)[:3, 3] - forward_kinematics(q - step, dh)[:3, 3]) / (
                2 * h
            )
        np.testing.assert_allclose(position_jacobian(q, dh), numeric, atol=1e-9)
    np.testing.assert_allclose(position_jacobian(poses[:40], dh)[7], position_jacobian(poses[7], dh), atol=1e-14)


def test_batch_shapes_and_single_calls_agree(poses):
    q = poses[:24].reshape(2, 3, 4, 6)
    batched = forward_kinematics(q)
    assert batched.shape == (2, 3, 4, 4, 4)
    np.testing.assert_allclose(batched[1, 2, 3], forward_kinematics(q[1, 2, 3]), atol=1e-14)
    assert forward_kinematics(q[:0].reshape(0, 6)).shape == (0, 4, 4)
    assert forward_kinematics([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]).shape == (4, 4)


def test_locked_wrist_functions_agree_with_the_full_model(poses):
    arm = poses[:30, :3]
    wrist = (0.3, -0.2, 0.1)
    full = forward_kinematics(np.concatenate([arm, np.broadcast_to(wrist, (30, 3))], axis=-1))
    np.testing.assert_allclose(forward_kinematics_locked_wrist(arm, wrist), full, atol=1e-14)
    np.testing.assert_allclose(end_effector_position(arm, wrist), full[:, :3, 3], atol=1e-14)
    np.testing.assert_allclose(end_effector_position(arm[4], wrist), full[4, :3, 3], atol=1e-14)
    locked_at_zero = forward_kinematics(np.concatenate([arm, np.zeros((30, 3))], axis=-1))
    np.testing.assert_allclose(end_effector_position(arm), locked_at_zero[:, :3, 3], atol=1e-14)
    np.testing.assert_allclose(
        arm_position_jacobian(arm, wrist),
        position_jacobian(np.concatenate([arm, np.broadcast_to(wrist, (30, 3))], -1))[..., :3],
    )


def test_outputs_do_not_alias_internal_state():
    first = forward_kinematics(np.zeros(6))
    first[:] = 7.0
    assert forward_kinematics(np.zeros(6))[3, 3] == 1.0


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros(5), r"shape \(6,\) or \(\.\.\., 6\), got shape \(5,\)"),
        (np.zeros((4, 7)), r"got shape \(4, 7\)"),
        (0.3, r"got shape \(\)"),
        ([0, 0, math.nan, 0, 0, 0], r"finite.*nan"),
        ([0, 0, 0, math.inf, 0, 0], r"finite.*inf"),
        (["a", "b", "c", "d", "e", "f"], r"convertible to float64.*'a'"),
        (np.zeros(6, dtype=complex), r"real joint angles.*complex"),
    ],
)
def test_bad_input_raises_value_error_naming_it(bad, message):
    with pytest.raises(ValueError, match=message):
        forward_kinematics(bad)


def test_bad_arm_input_names_the_argument():
    with pytest.raises(ValueError, match=r"q_arm must have shape \(3,\)"):
        end_effector_position(np.zeros(6))
    with pytest.raises(ValueError, match=r"wrist must be finite"):
        end_effector_position(np.zeros(3), wrist=(0, math.nan, 0))


def test_verify_model_reports_small_errors_and_detects_a_wrong_reference(monkeypatch):
    errors = verify_model(UR5_CB3, n_poses=200, seed=1)
    assert errors["fk_vs_product"] <= 1e-12 and errors["orthonormality"] <= 1e-12
    assert errors["determinant"] <= 1e-12 and errors["jacobian_vs_differences"] <= 1e-8
    assert errors["single_vs_batch"] <= 1e-14
    # The check can fail: against the paper's rounded table the manufacturer's model is off by ~1e-4 m.
    import replication.domain.kinematics as kin

    monkeypatch.setattr(kin, "numeric_dh_product", lambda q, dh: numeric_dh_product(q, PAPER_TABLE1))
    assert kin.verify_model(UR5_CB3, n_poses=20)["fk_vs_product"] > 1e-5


def test_dh_table_by_name():
    assert dh_table_by_name("ur5_cb3") is UR5_CB3
    with pytest.raises(ValueError, match=r"unknown DH table 'ur10'.*\['paper', 'ur5_cb3'\]"):
        dh_table_by_name("ur10")


def test_frame_origins_are_the_partial_products(poses):
    from replication.domain.kinematics import frame_origins

    q = poses[3]
    origins = frame_origins(q, UR5_CB3)
    assert origins.shape == (7, 3)
    np.testing.assert_array_equal(origins[0], 0.0)
    for i in range(1, 7):
        # frame i's origin from the independent product of the first i Eq. 1 matrices:
        reference = np.eye(4)
        for theta, a, d, alpha in list(zip(q, UR5_CB3.a, UR5_CB3.d, UR5_CB3.alpha, strict=True))[:i]:
            ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
            reference = reference @ np.array(
                [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
            )
        np.testing.assert_allclose(origins[i], reference[:3, 3], atol=1e-12)
    np.testing.assert_allclose(origins[6], forward_kinematics(q, UR5_CB3)[:3, 3], atol=1e-12)


def test_derivation_cache_round_trips_and_can_be_disabled(tmp_path, monkeypatch):
    from replication.domain.kinematics import _cached_derivation

    calls = []

    def derive():
        calls.append(1)
        return end_effector_transform(PAPER_TABLE1)

    monkeypatch.setenv("REPLICATION_CACHE", str(tmp_path))
    first = _cached_derivation("test", PAPER_TABLE1, derive)
    second = _cached_derivation("test", PAPER_TABLE1, derive)
    assert len(calls) == 1 and len(list(tmp_path.iterdir())) == 1
    assert second == first
    (next(tmp_path.iterdir())).write_text("not sympy (")  # a damaged cache entry is derived again
    assert _cached_derivation("test", PAPER_TABLE1, derive) == first and len(calls) == 2
    monkeypatch.setenv("REPLICATION_CACHE", "")
    _cached_derivation("test", PAPER_TABLE1, derive)
    assert len(calls) == 3
