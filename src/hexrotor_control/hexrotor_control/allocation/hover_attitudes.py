"""Which attitudes an airframe can hover at, and the nearest one it can when it cannot.

Hovering at attitude R needs the body wrench ``[R^T m g e_z, 0]`` (eq. 52 at rest,
:func:`~hexrotor_control.allocation.demand.hover_demand`), so feasibility depends only on the
body "up" ``b = R^T e_z``. Fixed-pitch rotors push one way (thrust k1 v^2 >= 0, eq. 35): the
hover commands must stay within limits, which only a part of the sphere of ``b`` allows.

* Hover margin: the smallest distance of the hover commands to a command limit, as a share of
  each rotor's range, in the *linear* allocation variable x (fixed pitch u = v^2 of eq. 43,
  variable pitch theta): ``min_i min(x_i - lo_i, hi_i - x_i) / (hi_i - lo_i)`` over the working
  rotors (failed ones are held at the safe command). 0.5 is the most there is; negative means
  the hover commands are outside the limits; ``-inf`` means the working rotors cannot make the
  hover wrench at all (e.g. five rotors off the attitudes where it lies in their span).
* Fixed pitch with up to six working rotors: x = B^+ (W [b; 0] - w_failed) (eq. 43; B^-1 for six),
  vectorised over attitudes. Variable pitch with three opposite-spin pairs: at zero torque eq. 33
  gives theta_a = theta_b = 1/2 P^-1 f_b (the theta^2 reaction torques of a pair cancel), so the
  exact allocation (eq. 31-34) is linear in b as well; its matrix is read off the exact allocation
  and checked at construction. Otherwise: per attitude, the exact allocation (variable pitch) or an
  LP maximising the margin (fixed pitch, more than six working rotors).
* Nearest: the hoverable attitude at the smallest rotation angle from the requested one. For a
  target up b' the smallest rotation from R to an attitude with up b' is R' = R D, D the minimal
  rotation taking b' to b (in world axes a tilt about a horizontal axis: the heading is kept), and
  its angle is the great-circle angle between b and b'. So the search is for the nearest b' on the
  sphere that has the margin: the nearest of a set of hoverable candidate ups (level, the optional
  reference, a Fibonacci sphere, and the edge of the hoverable set along 720 great circles out of
  level), bisection along the arc towards it, then a shrinking ring search around the result
  (within 0.02 deg of a ten times finer search for the shipped airframes). It always finds an
  attitude when level (or the reference) has the margin.

Quaternions x, y, z, w, body -> world (ENU).
"""
from __future__ import annotations

from typing import Iterable

import numpy as np
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from hexrotor_control.allocation.demand import hover_demand
from hexrotor_control.allocation.methods import EXACT
from hexrotor_control.allocation.model import WRENCH_TOL, EffectivenessModel
from hexrotor_control.model.airframe import Airframe
from hexrotor_control.model.frames import UP_ENU
from hexrotor_control.model.geometry import reference_plane_normal

# Default manoeuvre margin, share of each rotor's range of u = v^2 (so of its thrust, k1 u): 5 % of
# every rotor's thrust range (2 N of the paper rotor's 40.5 N) stays free in both directions at the
# held attitude, room for the attitude and position loops' corrections around hover (a step or a
# gust asks for force and torque on top of the weight) without saturating a rotor.
DEFAULT_MARGIN = 0.05
MARGIN_TOL = 1e-9  # share of the range: "has the margin"
CANDIDATES = 4096  # Fibonacci-sphere candidate ups for the nearest search (~3.2 deg apart)
SLOW_CANDIDATES = 512  # ... when every up needs its own solve (~9 deg apart)
BISECTIONS = 32  # along an arc: 2^-32 of it
RING_POINTS = 8  # points per ring of the local refinement
RING_RADIUS = np.radians(1.0)  # first ring radius of the local refinement (about the candidates' spacing)
RING_HALVINGS = 6  # ring radii: RING_RADIUS halved this many times (to 0.03 deg)
RING_REPEATS = 1  # rings per radius
RAY_DIRECTIONS = 720  # great circles out of level whose exit from the hoverable set are candidates
TILT_STEP = np.radians(0.5)  # scan step along them before the bisection
LINEARITY_TOL = 1e-9  # share of the range: the hover solution is linear in b


def _as_attitudes(attitudes: np.ndarray) -> tuple[np.ndarray, bool]:
    q = np.asarray(attitudes, dtype=float)
    single = q.ndim == 1
    q = np.atleast_2d(q)
    if q.shape[1] != 4 or not np.isfinite(q).all():
        raise ValueError(f"attitudes: expected finite quaternions (x, y, z, w) of shape (4,) or (N, 4), got {q.shape}")
    return q, single


def body_up(attitudes: np.ndarray) -> np.ndarray:
    """(N, 3) world up in body axes, R^T e_z (the direction hovering needs the force along)."""
    return Rotation.from_quat(np.atleast_2d(attitudes)).inv().apply(UP_ENU).reshape(-1, 3)


def tilt_from_level(airframe: Airframe, attitudes: np.ndarray) -> np.ndarray | float:
    """The rotation angle (rad) from ``attitudes`` to the nearest level attitude: angle(R n_xyz, e_z).

    Every level attitude has R n_xyz = e_z, and no rotation moves n_xyz by more than its angle,
    so this tilt is the smallest rotation angle to any level attitude (any heading).
    """
    q, single = _as_attitudes(attitudes)
    cosine = Rotation.from_quat(q).apply(reference_plane_normal(airframe)) @ UP_ENU
    angles = np.arccos(np.clip(cosine, -1.0, 1.0))
    return float(angles[0]) if single else angles


def fibonacci_sphere(count: int) -> np.ndarray:
    """(count, 3) nearly uniform unit vectors (golden-angle spiral)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + np.sqrt(5.0)) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _unit_rows(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def _perpendicular(vectors: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each row."""
    helper = np.where(np.abs(vectors[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    return _unit_rows(np.cross(vectors, helper))


def _arc_axes(start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit axes and angles of the great-circle arcs start -> end (rows; antipodes: any axis)."""
    cross = np.cross(start, end)
    sines = np.linalg.norm(cross, axis=1)
    angles = np.arctan2(sines, np.sum(start * end, axis=1))
    degenerate = sines < 1e-12
    axes = np.where(degenerate[:, None], _perpendicular(start), cross / np.where(degenerate, 1.0, sines)[:, None])
    return axes, angles


def _along_arcs(start: np.ndarray, axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotate each start row about its (perpendicular) axis by its angle (Rodrigues)."""
    return start * np.cos(angles)[:, None] + np.cross(axes, start) * np.sin(angles)[:, None]


class HoverEnvelope:
    """Hover feasibility of one airframe with one set of failed rotors (0-based), precomputed."""

    def __init__(self, airframe: Airframe, failed: Iterable[int] = ()) -> None:
        self.airframe = airframe
        self.model = EffectivenessModel(airframe)
        self.rotors = self.model.rotor_set(failed)
        self.failed = tuple(int(i) for i in np.flatnonzero(self.rotors.failed))
        self.normal = reference_plane_normal(airframe)
        self._range = self.rotors.upper - self.rotors.lower
        self._failed_wrench = self.model.matrix[:, self.rotors.failed] @ self.rotors.safe_variable[self.rotors.failed]
        self._linear = self._linear_hover_map()
        self._vectorised = self._linear is not None  # else one solve (exact allocation or LP) per up
        if self._linear is not None:
            self._share_map = (self._linear[0] / self._range[:, None]).T  # (3, n)
            self._share_offset = (self._linear[1] - self.rotors.lower) / self._range
        self._on_a_curve = self._vectorised and self._linear[2] is not None  # hoverable ups: a curve, no area
        self._sphere: tuple[np.ndarray, np.ndarray] | None = None  # candidate ups and their margins
        self._hoverable: dict[float, np.ndarray] = {}  # margin -> candidate ups that have it

    # -- the hover commands
    def _linear_hover_map(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
        """(M, x0, N): the hover variable of the working rotors is x = M b + x0, and it makes the hover
        wrench iff N (W [b; 0] - w_failed) = 0 (N None: always, six working rotors); None if the
        hover solution is not linear in b."""
        weight, active = self.airframe.weight, self.rotors.active
        if not self.model.variable_pitch:
            if active.size > 6:
                return None  # not unique: the LP picks the largest margin
            matrix = self.model.matrix[:, active]
            pinv = self.rotors.pseudo_inverse  # eq. 43: B^-1 for six working rotors
            offset = -pinv @ self._failed_wrench
            residual = np.eye(6) - matrix @ pinv  # zero for six working rotors
            span_check = None if np.allclose(residual, 0.0, atol=1e-12) else residual
            return weight * pinv[:, :3], offset, span_check
        if self.failed:
            return None
        columns = np.array([EXACT.unconstrained(self.model, weight * np.r_[e, np.zeros(3)], self.rotors)
                            for e in np.eye(3)]).T  # eq. 31-34 at zero torque: theta = 1/2 P^-1 f_b per pair
        probe = fibonacci_sphere(8)
        exact = np.array([EXACT.unconstrained(self.model, hover_wrench, self.rotors)
                          for hover_wrench in np.hstack([weight * probe, np.zeros((8, 3))])])
        if np.max(np.abs(exact - probe @ columns.T) / self._range) > LINEARITY_TOL:
            return None
        return columns, np.zeros(active.size), None

    def _variable_margins(self, variables: np.ndarray) -> np.ndarray:
        share = (variables - self.rotors.lower) / self._range  # 0 at the lower limit, 1 at the upper
        return np.min(np.minimum(share, 1.0 - share), axis=-1)

    def up_margins(self, ups: np.ndarray) -> np.ndarray:
        """(N,) hover margin for body ups b (rows, unit)."""
        ups = np.atleast_2d(np.asarray(ups, dtype=float))
        if self._linear is not None:
            _, _, span_check = self._linear
            share = ups @ self._share_map + self._share_offset  # (x - lo) / (hi - lo), x = M b + x0
            margins = np.min(np.minimum(share, 1.0 - share), axis=1)
            if span_check is not None:  # fewer than six working rotors: is the hover wrench in their span?
                wrench = np.hstack([self.airframe.weight * ups, np.zeros((len(ups), 3))]) - self._failed_wrench
                error = np.abs(wrench @ span_check.T)
                margins[np.any(error > WRENCH_TOL + 1e-9 * np.abs(wrench), axis=1)] = -np.inf
            return margins
        return np.array([self._margin_one(up) for up in ups])

    def _margin_one(self, up: np.ndarray) -> float:
        wrench = np.r_[self.airframe.weight * up, np.zeros(3)]
        if self.model.variable_pitch:  # eq. 31-34 (three pairs) or Newton on eq. 26
            variable = EXACT.unconstrained(self.model, wrench, self.rotors)
            commands = self.model.full_commands(self.rotors, variable)
            return float(self._variable_margins(variable)) if self.model.reproduces(commands, wrench) else -np.inf
        # fixed pitch, more than six working rotors: max s with B u = w (eq. 39), lo + s r <= u <= hi - s r
        n = self.rotors.active.size
        ones = self._range[:, None]
        result = linprog(
            np.r_[np.zeros(n), -1.0],
            A_ub=np.vstack([np.hstack([-np.eye(n), ones]), np.hstack([np.eye(n), ones])]),
            b_ub=np.r_[-self.rotors.lower, self.rotors.upper],
            A_eq=np.hstack([self.model.matrix[:, self.rotors.active], np.zeros((6, 1))]),
            b_eq=wrench - self._failed_wrench,
            bounds=[(None, None)] * n + [(None, 0.5)], method="highs",
        )
        return float(result.x[-1]) if result.status == 0 else -np.inf

    def hover_variables(self, attitude: np.ndarray) -> np.ndarray:
        """The hover allocation variable of the working rotors at one attitude (u = v^2 or theta);
        beyond six working fixed-pitch rotors the least-squares one (eq. 43 with B^+), not the LP's."""
        up = body_up(attitude)[0]
        if self._linear is None:
            return EXACT.unconstrained(self.model, hover_demand(self.airframe, attitude), self.rotors)
        matrix, offset, _ = self._linear
        return matrix @ up + offset

    def hover_commands(self, attitude: np.ndarray) -> np.ndarray:
        """Rotor commands (all rotors; failed at the safe command) that hover at ``attitude``."""
        variables = self.hover_variables(attitude)
        return self.model.full_commands(self.rotors, self.model.to_commands(variables, self.rotors.active))

    def margins(self, attitudes: np.ndarray) -> np.ndarray | float:
        """Hover margin of one quaternion (a float) or of (N, 4) quaternions (an array)."""
        q, single = _as_attitudes(attitudes)
        margins = self.up_margins(body_up(q))
        return float(margins[0]) if single else margins

    def level_margin(self) -> float:
        return float(self.up_margins(self.normal)[0])

    # -- nearest
    def hoverable_candidates(self, margin: float) -> np.ndarray:
        """Candidate body ups with ``margin`` for the nearest search (cached per margin): level, the
        Fibonacci sphere (or the curve of consistent ups), and the edge of the hoverable set along
        RAY_DIRECTIONS great circles out of level (dense where the nearest point usually is)."""
        cached = self._hoverable.get(margin)
        if cached is not None:
            return cached
        if self._sphere is None:
            ups = np.vstack([self.normal, self._consistent_ups()])
            self._sphere = ups, self.up_margins(ups)
        ups, margins = self._sphere
        found = [ups[margins >= margin - MARGIN_TOL]]
        if self._vectorised and not self._on_a_curve:
            edge, ways = self._edge_of_hoverable(margin, RAY_DIRECTIONS)
            inside = (edge > 0.0) & (edge < np.pi)
            found.append(np.cos(edge[inside])[:, None] * self.normal + np.sin(edge[inside])[:, None] * ways[inside])
        candidates = np.vstack(found)
        if len(self._hoverable) >= 8:
            self._hoverable.clear()
        self._hoverable[margin] = candidates
        return candidates

    def _consistent_ups(self) -> np.ndarray:
        """Unit ups whose hover wrench the working rotors can make: the sphere, or (fewer than six
        working fixed-pitch rotors) its intersection with the affine set N W b = N w_failed."""
        if not self._vectorised:
            return fibonacci_sphere(SLOW_CANDIDATES)
        if not self._on_a_curve:
            return fibonacci_sphere(CANDIDATES)
        span_check = self._linear[2]
        a = self.airframe.weight * span_check[:, :3]
        _, singular, vt = np.linalg.svd(a)
        rank = int(np.sum(singular > 1e-9 * max(singular[0], 1e-300)))
        centre = np.linalg.pinv(a) @ (span_check @ self._failed_wrench)
        radius_sq = 1.0 - centre @ centre
        null = vt[rank:]
        if radius_sq < 0.0 or len(null) == 0:
            return centre[None, :] if abs(radius_sq) < 1e-9 else np.zeros((0, 3))
        radius = np.sqrt(radius_sq)
        if len(null) == 1:
            return np.vstack([centre + radius * null[0], centre - radius * null[0]])
        if len(null) == 2:
            angles = np.linspace(0.0, 2.0 * np.pi, 10 * CANDIDATES, endpoint=False)
            return centre + radius * (np.outer(np.cos(angles), null[0]) + np.outer(np.sin(angles), null[1]))
        return fibonacci_sphere(CANDIDATES)

    def nearest_ups(self, ups: np.ndarray, margin: float,
                    extra: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For each unit body up (rows): itself if it has ``margin``, else the nearest up (great-circle
        angle) that has it; and which were replaced. ValueError if no candidate has the margin."""
        ups = np.atleast_2d(np.asarray(ups, dtype=float))
        result = ups.copy()
        need = self.up_margins(ups) < margin - MARGIN_TOL
        if not need.any():
            return result, need
        good = self.hoverable_candidates(margin)
        if extra is not None:
            extra = _unit_rows(np.atleast_2d(extra))
            good = np.vstack([good, extra[self.up_margins(extra) >= margin - MARGIN_TOL]])
        if good.size == 0:
            failed = f" with rotors {[i + 1 for i in self.failed]} failed" if self.failed else ""
            raise ValueError(f"airframe {self.airframe.name!r} cannot hover at any attitude{failed} with a "
                             f"margin of {margin:g} (level margin {self.level_margin():.3f})")
        start, copies = np.unique(ups[need], axis=0, return_inverse=True)  # trajectories repeat attitudes
        best = np.vstack([good[np.argmax(chunk @ good.T, axis=1)] for chunk in np.array_split(
            start, max(1, len(start) // 512))])  # the nearest candidate, in chunks of the (K, C) products
        if self._on_a_curve:  # the dense samples on the curve are the answer (0.01 deg apart on it)
            result[need] = best[copies.reshape(-1)]
            return result, need
        best = self._enter(start, best, margin)
        if not self._vectorised:  # a solve per up: no ring refinement (resolution ~ the candidates')
            result[need] = best[copies.reshape(-1)]
            return result, need
        ring = np.linspace(0.0, 2.0 * np.pi, RING_POINTS, endpoint=False)
        for step in range(RING_HALVINGS * RING_REPEATS):
            radius = RING_RADIUS * 0.5 ** (step // RING_REPEATS)
            e1 = _perpendicular(best)
            e2 = np.cross(best, e1)
            points = (best[:, None, :] * np.cos(radius)
                      + np.sin(radius) * (np.cos(ring)[None, :, None] * e1[:, None, :]
                                          + np.sin(ring)[None, :, None] * e2[:, None, :]))  # (K, J, 3)
            ok = self.up_margins(points.reshape(-1, 3)).reshape(len(best), RING_POINTS) >= margin
            closeness = np.where(ok, np.einsum("kjd,kd->kj", points, start), -np.inf)
            pick = np.argmax(closeness, axis=1)
            improves = closeness[np.arange(len(best)), pick] > np.sum(start * best, axis=1)
            if improves.any():
                best[improves] = self._enter(start[improves], points[improves, pick[improves]], margin)
        result[need] = best[copies.reshape(-1)]
        return result, need

    def _enter(self, start: np.ndarray, target: np.ndarray, margin: float) -> np.ndarray:
        """Bisection on each arc start (without ``margin``) -> target (with it): where the arc enters
        the set of ups with it (the target itself if the bisection ends without it)."""
        axes, angles = _arc_axes(start, target)
        low, high = np.zeros(len(start)), angles.copy()
        for _ in range(BISECTIONS):
            middle = 0.5 * (low + high)
            ok = self.up_margins(_along_arcs(start, axes, middle)) >= margin
            high = np.where(ok, middle, high)
            low = np.where(ok, low, middle)
        points = _along_arcs(start, axes, high)
        ok = self.up_margins(points) >= margin
        return np.where(ok[:, None], points, target)

    def nearest(self, attitudes: np.ndarray, margin: float = DEFAULT_MARGIN,
                reference: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(N, 4) attitudes with the margin and an (N,) bool "replaced": each requested attitude if it
        has ``margin``, else the hoverable one at the smallest rotation angle from it (module text).
        ``reference``: a further attitude (e.g. the current one) whose up is also a candidate."""
        q, _ = _as_attitudes(attitudes)
        ups = body_up(q)  # (a kept attitude is returned as given, a replacement is a unit quaternion)
        extra = None if reference is None else body_up(reference)
        targets, replaced = self.nearest_ups(ups, margin, extra)
        result = q.copy()
        if replaced.any():
            axes, angles = _arc_axes(targets[replaced], ups[replaced])  # D: target up -> requested up
            tilt = Rotation.from_rotvec(axes * angles[:, None])
            result[replaced] = (Rotation.from_quat(q[replaced]) * tilt).as_quat()  # R' = R D, R'^T e_z = b'
        return result, replaced

    def check_level(self, margin: float, name: str = "margin") -> None:
        """ValueError (naming ``name``) if the level attitude does not have ``margin``."""
        level = self.level_margin()
        if level < margin - MARGIN_TOL:
            raise ValueError(f"{name}: airframe {self.airframe.name!r} cannot hover level with a margin of "
                             f"{margin:g} (its level hover margin is {level:.3f})")

    # -- reported facts
    def hoverable_tilts(self, margin: float = DEFAULT_MARGIN, directions: int = 36) -> np.ndarray:
        """(directions,) rad: per tilt direction (evenly spaced about n_xyz), the largest tilt from
        level up to which every tilt has ``margin`` (0 if level has not, pi if all have)."""
        return self._edge_of_hoverable(margin, directions)[0]

    def _edge_of_hoverable(self, margin: float, directions: int) -> tuple[np.ndarray, np.ndarray]:
        """Per direction about n_xyz: the tilt of the first exit from the hoverable set along the
        great circle out of level (scan in TILT_STEP steps, then bisection), and the directions."""
        e1 = _perpendicular(self.normal[None, :])[0]
        e2 = np.cross(self.normal, e1)
        headings = np.linspace(0.0, 2.0 * np.pi, directions, endpoint=False)
        ways = np.outer(np.cos(headings), e1) + np.outer(np.sin(headings), e2)
        steps = np.linspace(0.0, np.pi, round(np.pi / TILT_STEP) + 1)
        ups = (np.cos(steps)[None, :, None] * self.normal + np.sin(steps)[None, :, None] * ways[:, None, :])
        ok = self.up_margins(ups.reshape(-1, 3)).reshape(directions, steps.size) >= margin
        first_bad = np.where(ok.all(axis=1), steps.size, np.argmin(ok, axis=1))
        low = steps[np.maximum(first_bad - 1, 0)]
        high = np.where(first_bad < steps.size, steps[np.minimum(first_bad, steps.size - 1)], steps[-1])
        for _ in range(30):  # refine the edge between the last good and the first bad step
            middle = 0.5 * (low + high)
            ok = self.up_margins(np.cos(middle)[:, None] * self.normal + np.sin(middle)[:, None] * ways) >= margin
            low, high = np.where(ok, middle, low), np.where(ok, high, middle)
        return np.where(first_bad == 0, 0.0, np.where(first_bad == steps.size, np.pi, low)), ways

    def upside_down_margin(self) -> float:
        """Hover margin with the reference-plane normal pointing down (any heading)."""
        return float(self.up_margins(-self.normal)[0])


_ENVELOPES: dict[tuple[int, frozenset[int]], HoverEnvelope] = {}


def hover_envelope(airframe: Airframe, failed: Iterable[int] = ()) -> HoverEnvelope:
    """The :class:`HoverEnvelope` of ``airframe`` with ``failed`` rotors, built once (a few kept)."""
    key = (id(airframe), frozenset(int(i) for i in failed))
    cached = _ENVELOPES.get(key)
    if cached is None or cached.airframe is not airframe:
        if len(_ENVELOPES) >= 16:
            _ENVELOPES.clear()
        cached = _ENVELOPES[key] = HoverEnvelope(airframe, key[1])
    return cached


def hover_margin(airframe: Airframe, attitudes: np.ndarray, failed: Iterable[int] = ()) -> np.ndarray | float:
    """Hover margin (module text) of one quaternion (float) or (N, 4) quaternions (array)."""
    return hover_envelope(airframe, failed).margins(attitudes)


def can_hover(airframe: Airframe, attitude: np.ndarray, margin: float = DEFAULT_MARGIN,
              failed: Iterable[int] = ()) -> bool:
    """Whether the hover commands at ``attitude`` keep ``margin`` of every working rotor's range."""
    return bool(hover_envelope(airframe, failed).margins(np.asarray(attitude, dtype=float).reshape(4))
                >= margin - MARGIN_TOL)


def nearest_hoverable_attitude(airframe: Airframe, attitude: np.ndarray, margin: float = DEFAULT_MARGIN,
                               failed: Iterable[int] = (), reference: np.ndarray | None = None) -> np.ndarray:
    """``attitude`` if it can hover with ``margin``, else the attitude at the smallest rotation angle
    from it that can (module text); ValueError if none can."""
    result, _ = hover_envelope(airframe, failed).nearest(np.asarray(attitude, dtype=float).reshape(4), margin, reference)
    return result[0]
