"""Denavit–Hartenberg model of the UR5-sized arm (paper §4.3, Table 1, Eq. 1–2).

One parameter table feeds both the symbolic derivation and the numeric code: the symbolic
matrices are built from the table with exact numbers, simplified with sympy, and the numeric
functions are generated from those expressions by :func:`sympy.lambdify` (never hand-copied).

The paper's Table 1 labels its first column "α" twice; the first is the link length ``a``
(standard DH, ``A_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)``). The end-effector "centre" is the
origin of frame 6. In the paper's task only base, shoulder and elbow move; the wrists are locked
(at 0 rad by default: our interpretation, see :data:`LOCKED_WRIST`).
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from replication.common.files import atomic_write_text

if TYPE_CHECKING:
    import pandas as pd
    import torch

__all__ = [
    "DH_TABLES",
    "LOCKED_WRIST",
    "PAPER_TABLE1",
    "THETA",
    "UR5_CB3",
    "UR5_CHECK_POSES",
    "CompiledModel",
    "DHJoint",
    "DHTable",
    "GeneratedFunction",
    "arm_position_jacobian",
    "compiled_model",
    "dh_table_by_name",
    "dh_table_frame",
    "dh_transform",
    "end_effector_position",
    "end_effector_transform",
    "forward_kinematics",
    "forward_kinematics_locked_wrist",
    "frame_origins",
    "link_transforms",
    "numeric_dh_product",
    "position_jacobian",
    "symbolic_position_jacobian",
    "verify_model",
]


@dataclass(frozen=True)
class DHJoint:
    """One row of a standard DH table; lengths in metres, angles in radians."""

    name: str
    a: float
    """Link length a_i (the first, mislabelled "α" column of the paper's Table 1)."""
    d: float
    """Link offset d_i."""
    alpha: float
    """Link twist α_i."""


@dataclass(frozen=True)
class DHTable:
    """A serial arm's standard DH table, one :class:`DHJoint` per revolute joint."""

    name: str
    joints: tuple[DHJoint, ...]

    def __post_init__(self) -> None:
        if len(self.joints) != 6:
            raise ValueError(f"a DH table for this arm has 6 joints, got {len(self.joints)}")

    @property
    def a(self) -> tuple[float, ...]:
        return tuple(j.a for j in self.joints)

    @property
    def d(self) -> tuple[float, ...]:
        return tuple(j.d for j in self.joints)

    @property
    def alpha(self) -> tuple[float, ...]:
        return tuple(j.alpha for j in self.joints)


_JOINT_NAMES = ("base", "shoulder", "elbow", "wrist1", "wrist2", "wrist3")
_TWISTS = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)


def _table(name: str, a: tuple[float, ...], d: tuple[float, ...]) -> DHTable:
    return DHTable(
        name, tuple(DHJoint(n, ai, di, al) for n, ai, di, al in zip(_JOINT_NAMES, a, d, _TWISTS, strict=True))
    )


PAPER_TABLE1 = _table(
    "paper Table 1",
    a=(0.0, -0.4250, -0.3923, 0.0, 0.0, 0.0),
    d=(0.0892, 0.0, 0.0, 0.1092, 0.0946, 0.0823),
)
"""The paper's Table 1 (the manufacturer's UR5 values rounded to 4 digits)."""

UR5_CB3 = _table(
    "UR5 (CB3), manufacturer",
    a=(0.0, -0.425, -0.39225, 0.0, 0.0, 0.0),
    d=(0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823),
)
"""The manufacturer's exact UR5 (CB3) table, which has published check values."""

DH_TABLES = {"paper": PAPER_TABLE1, "ur5_cb3": UR5_CB3}
"""The DH tables by the names the notebooks and the configuration use."""


def dh_table_by_name(name: str) -> DHTable:
    """The DH table called ``name`` (a key of :data:`DH_TABLES`)."""
    try:
        return DH_TABLES[name]
    except KeyError:
        raise ValueError(f"unknown DH table {name!r}; expected one of {sorted(DH_TABLES)}") from None


LOCKED_WRIST = (0.0, 0.0, 0.0)
"""Angles (rad) of wrist1..wrist3 while locked. The paper locks them without saying where:
0 rad is our interpretation."""

THETA = sp.symbols("theta1:7", real=True)
"""The joint-angle symbols θ1…θ6."""


# --- symbolic model -------------------------------------------------------------------------


def _exact_length(x: float) -> sp.Rational:
    return sp.Rational(repr(float(x)))


def _exact_angle(x: float) -> sp.Expr:
    """A twist angle as an exact multiple of π (all DH twists of a UR arm are)."""
    return sp.nsimplify(float(x) / math.pi, rational=True, tolerance=1e-12) * sp.pi


def dh_transform(theta: sp.Expr, a: sp.Expr, d: sp.Expr, alpha: sp.Expr) -> sp.Matrix:
    """Eq. 1: the homogeneous transform from frame i−1 to frame i of standard DH."""
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


@cache
def link_transforms(dh: DHTable) -> tuple[sp.Matrix, ...]:
    """Eq. 1 for each joint: A_1(θ1) … A_6(θ6) with the table's values as exact numbers."""
    return tuple(
        sp.simplify(dh_transform(th, _exact_length(j.a), _exact_length(j.d), _exact_angle(j.alpha)))
        for th, j in zip(THETA, dh.joints, strict=True)
    )


def _cached_derivation(kind: str, dh: DHTable, derive: Callable[[], sp.Matrix]) -> sp.Matrix:
    """``derive()``, or its result from an earlier process.

    Simplifying 0T6 takes seconds; each training worker and notebook kernel would pay it again. The
    simplified matrix is kept as ``sympy.srepr`` text in a cache folder (``REPLICATION_CACHE``, default
    ``~/.cache/atrtd3-replication``; empty to disable), keyed by the table, this file and sympy's version,
    so that any change to either derives afresh. The tests check the result numerically either way.
    """
    folder = os.environ.get("REPLICATION_CACHE", str(Path.home() / ".cache" / "atrtd3-replication"))
    if not folder:
        return derive()
    key = hashlib.sha256(f"{kind}|{dh!r}|{sp.__version__}|{Path(__file__).read_bytes().hex()}".encode()).hexdigest()[
        :24
    ]
    path = Path(folder) / f"{kind}-{key}.srepr"
    try:
        return sp.Matrix(sp.sympify(path.read_text()))
    except (OSError, sp.SympifyError, TypeError, ValueError):
        pass
    matrix = derive()
    try:
        atomic_write_text(path, sp.srepr(matrix))
    except OSError:
        pass  # a read-only home: derive every time
    return matrix


@cache
def end_effector_transform(dh: DHTable) -> sp.Matrix:
    """Eq. 2: 0T6 = A_1 ⋯ A_6 as a simplified symbolic matrix of θ1…θ6."""

    def derive() -> sp.Matrix:
        product = sp.eye(4)
        for link in link_transforms(dh):
            product = product * link
        return product.applyfunc(sp.trigsimp)

    return _cached_derivation("t06", dh, derive)


@cache
def symbolic_position_jacobian(dh: DHTable) -> sp.Matrix:
    """∂p/∂θ (3 × 6) of the end-effector position p = 0T6[:3, 3]."""
    return _cached_derivation(
        "jacobian", dh, lambda: end_effector_transform(dh)[:3, 3].jacobian(THETA).applyfunc(sp.trigsimp)
    )


# --- generated numeric code -----------------------------------------------------------------


class GeneratedFunction:
    """Numeric code generated from a symbolic matrix of θ1…θ6 by :func:`sympy.lambdify`.

    Constant entries are evaluated once into a template; the others are generated twice from the
    same expressions: with the ``math`` module for one pose (no array overhead) and with ``torch``
    (float64) for batches, whose vectorised sin/cos run several times faster than numpy's here. The
    batch code is generated on first use, so that single poses (the environment, the figures) and
    the analysis never import torch.
    """

    def __init__(self, matrix: sp.Matrix) -> None:
        self.shape = matrix.shape
        flat = list(matrix)
        self.varying = [i for i, e in enumerate(flat) if e.free_symbols]
        self.template = np.array([0.0 if e.free_symbols else float(e) for e in flat])
        self._entries = [flat[i] for i in self.varying]
        self.scalar: Callable[..., list[float]] = sp.lambdify(THETA, self._entries, modules="math", cse=True)

    @cached_property
    def batch(self) -> Callable[..., list[torch.Tensor]]:
        """The entries for batches of angles, one torch float64 tensor per joint angle (imports torch)."""
        return sp.lambdify(THETA, self._entries, modules="torch", cse=True)

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """Evaluate at validated joint angles q of shape (6,) or (..., 6) → (..., *shape)."""
        if q.ndim == 1:
            out = self.template.copy()
            out[self.varying] = self.scalar(*q.tolist())
            return out.reshape(self.shape)
        import torch

        batch = q.shape[:-1]
        # one contiguous row per joint angle: elementwise kernels run faster than on strided columns
        angles = torch.from_numpy(np.ascontiguousarray(q.reshape(-1, 6).T))
        entries = torch.empty((len(self.template), angles.shape[1]), dtype=torch.float64)
        constant = [i for i in range(len(self.template)) if i not in self.varying]
        entries[constant] = torch.from_numpy(self.template[constant])[:, None]
        for row, values in zip(self.varying, self.batch(*angles.unbind(0)), strict=True):
            entries[row] = values
        return entries.T.numpy().reshape(*batch, *self.shape)


class CompiledModel:
    """The numeric functions generated from one DH table's symbolic model."""

    def __init__(self, dh: DHTable) -> None:
        self.dh = dh

    @cached_property
    def transform(self) -> GeneratedFunction:
        """0T6 (4 × 4)."""
        return GeneratedFunction(end_effector_transform(self.dh))

    @cached_property
    def position(self) -> GeneratedFunction:
        """The end-effector position 0T6[:3, 3] (3 × 1)."""
        return GeneratedFunction(end_effector_transform(self.dh)[:3, 3])

    @cached_property
    def frame_origins(self) -> GeneratedFunction:
        """Origins of frames 0…6 (7 × 3), for drawing the arm: translations of A_1 ⋯ A_i."""
        origins, product = [sp.zeros(1, 3)], sp.eye(4)
        for link in link_transforms(self.dh):
            product = product * link
            origins.append(product[:3, 3].T)
        return GeneratedFunction(sp.Matrix.vstack(*origins))

    @cached_property
    def jacobian(self) -> GeneratedFunction:
        """∂p/∂θ (3 × 6)."""
        return GeneratedFunction(symbolic_position_jacobian(self.dh))


@cache
def compiled_model(dh: DHTable) -> CompiledModel:
    """The (cached) numeric model of ``dh``; its symbolic parts are derived on first use."""
    return CompiledModel(dh)


# --- numeric API ----------------------------------------------------------------------------


def _joint_array(q: ArrayLike, n: int, name: str) -> np.ndarray:
    """``q`` as a finite float64 array of shape (..., n), or a ValueError saying what is wrong."""
    if np.iscomplexobj(q):
        raise ValueError(f"{name} must be real joint angles (rad), got a complex array")
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} must be convertible to float64 joint angles, got {q!r} ({err})") from None
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(f"{name} must have shape ({n},) or (..., {n}), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = arr[~np.isfinite(arr)]
        raise ValueError(f"{name} must be finite, got non-finite value(s) {bad[:6].tolist()}")
    return arr


def forward_kinematics(q: ArrayLike, dh: DHTable = PAPER_TABLE1) -> np.ndarray:
    """Eq. 2: 0T6 for joint angles q of shape (6,) or (..., 6) → (4, 4) or (..., 4, 4)."""
    return compiled_model(dh).transform(_joint_array(q, 6, "q"))


def _with_wrist(q_arm: ArrayLike, wrist: ArrayLike) -> np.ndarray:
    q_arm = _joint_array(q_arm, 3, "q_arm")
    wrist = _joint_array(wrist, 3, "wrist")
    wrist = np.broadcast_to(wrist, (*q_arm.shape[:-1], 3))
    return np.concatenate([q_arm, wrist], axis=-1)


def forward_kinematics_locked_wrist(
    q_arm: ArrayLike, wrist: ArrayLike = LOCKED_WRIST, dh: DHTable = PAPER_TABLE1
) -> np.ndarray:
    """0T6 for the three moving joints (base, shoulder, elbow; shape (..., 3)), wrists locked at ``wrist``."""
    return forward_kinematics(_with_wrist(q_arm, wrist), dh)


def end_effector_position(q_arm: ArrayLike, wrist: ArrayLike = LOCKED_WRIST, dh: DHTable = PAPER_TABLE1) -> np.ndarray:
    """Position of the end-effector centre (origin of frame 6), shape (..., 3), wrists locked."""
    return compiled_model(dh).position(_with_wrist(q_arm, wrist))[..., 0]


def frame_origins(q: ArrayLike, dh: DHTable = PAPER_TABLE1) -> np.ndarray:
    """Origins of the base frame and frames 1…6 for q (..., 6) → (..., 7, 3): the arm's joints, for drawing."""
    return compiled_model(dh).frame_origins(_joint_array(q, 6, "q"))


def position_jacobian(q: ArrayLike, dh: DHTable = PAPER_TABLE1) -> np.ndarray:
    """∂p/∂θ of the end-effector position for q of shape (..., 6) → (..., 3, 6), derived symbolically."""
    return compiled_model(dh).jacobian(_joint_array(q, 6, "q"))


def arm_position_jacobian(q_arm: ArrayLike, wrist: ArrayLike = LOCKED_WRIST, dh: DHTable = PAPER_TABLE1) -> np.ndarray:
    """∂p/∂(θ_base, θ_shoulder, θ_elbow) with the wrists locked, shape (..., 3, 3)."""
    return position_jacobian(_with_wrist(q_arm, wrist), dh)[..., :3]


# --- independent references -----------------------------------------------------------------


def numeric_dh_product(q: ArrayLike, dh: DHTable = PAPER_TABLE1) -> np.ndarray:
    """Eq. 1–2 evaluated directly for one pose: six float 4×4 matrices multiplied in numpy.

    Independent of the symbolic path (no sympy, no generated code); the tests, the Table 1
    notebook and the benchmark use it as the reference.
    """
    transform = np.eye(4)
    for theta, a, d, alpha in zip(np.asarray(q, dtype=np.float64), dh.a, dh.d, dh.alpha, strict=True):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        transform = transform @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
        )
    return transform


UR5_CHECK_POSES = (
    ((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (-0.81725, -0.19145, -0.005491), ((1, 0, 0), (0, 0, -1), (0, 1, 0))),
    ((0.0, -math.pi / 2, 0.0, -math.pi / 2, 0.0, 0.0), (0.0, -0.19145, 1.001059), None),
)
"""Published check values of the manufacturer's UR5 (CB3) table, standard DH, base frame at joint 1:
(q, end-effector position, rotation or None where none is published)."""


def dh_table_frame(dh: DHTable, paper_labels: bool = False) -> pd.DataFrame:
    """The DH table as a pandas DataFrame, one row per joint (ASCII labels, safe in CSV and LaTeX).

    ``paper_labels=True`` reproduces the paper's header, whose first column is mislabelled "alpha"
    (it holds the link length a); otherwise the columns are a, d, alpha, theta. Twists are written
    as exact multiples of pi, as the paper prints them.
    """
    import pandas as pd

    columns = ["alpha", "d", "alpha", "theta"] if paper_labels else ["a (m)", "d (m)", "alpha (rad)", "theta"]
    rows = [[j.a, j.d, str(_exact_angle(j.alpha)), f"theta{i}"] for i, j in enumerate(dh.joints, start=1)]
    return pd.DataFrame(rows, index=pd.Index([j.name.capitalize() for j in dh.joints], name="Joint"), columns=columns)


def verify_model(
    dh: DHTable = PAPER_TABLE1, n_poses: int = 1000, seed: int = 0, step: float = 1e-6
) -> dict[str, float]:
    """Worst-case errors of the generated model at ``n_poses`` random poses (the checks the tests make).

    Returns the maximum of: |generated − independent Eq. 1 product| (``fk_vs_product``),
    |RᵀR − I| (``orthonormality``), |det R − 1| (``determinant``), |J − central differences|
    (``jacobian_vs_differences``, step ``step``) and |single call − batched call| (``single_vs_batch``).
    """
    if n_poses < 1:
        raise ValueError(f"n_poses must be at least 1, got {n_poses}")
    q = np.random.default_rng(seed).uniform(-2 * np.pi, 2 * np.pi, size=(n_poses, 6))
    transforms = forward_kinematics(q, dh)
    reference = np.stack([numeric_dh_product(p, dh) for p in q])
    rotations = transforms[:, :3, :3]
    eye = np.eye(6)
    differences = np.stack(
        [
            (forward_kinematics(q + step * e, dh) - forward_kinematics(q - step * e, dh))[:, :3, 3] / (2 * step)
            for e in eye
        ],
        axis=-1,
    )
    return {
        "fk_vs_product": float(np.abs(transforms - reference).max()),
        "orthonormality": float(np.abs(rotations @ np.swapaxes(rotations, -1, -2) - np.eye(3)).max()),
        "determinant": float(np.abs(np.linalg.det(rotations) - 1.0).max()),
        "jacobian_vs_differences": float(np.abs(position_jacobian(q, dh) - differences).max()),
        "single_vs_batch": float(
            max(np.abs(forward_kinematics(p, dh) - t).max() for p, t in zip(q[:100], transforms, strict=False))
        ),
    }
