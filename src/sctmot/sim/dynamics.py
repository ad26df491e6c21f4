"""Swarm dynamics of SynthSwarm: formations, leader paths, second-order followers, sub-swarms.

World frame (metres): ``X`` right, ``Y`` up, ``Z`` forward along the observer camera's rest axis
(the camera sits at the origin). Every sub-swarm has a *leader* that flies a scheduled manoeuvre
profile (turns, S-curves, climbs, speed changes) and keeps itself inside an arena in front of the
camera. Followers hold formation slots through second-order dynamics::

    a_i = a_ref + k_p (s_i - p_i) + k_d (v_ref - v_i) + k_sep Σ_j sep(p_i - p_j) + k_ali (mean_j v_j - v_i)
          + k_form mean_j ((p_j - s_j) - (p_i - s_i))

where the slot reference ``s_i`` is the leader's state *as seen* ``τ_i`` seconds ago (``τ_i`` grows
with the slot's rank from the leader) extrapolated to now, plus the slot offset rotated into the
leader's heading. A manoeuvre therefore reaches the back of the formation later than the front,
and separation/alignment couple each UAV to its neighbours: a disturbance of one UAV changes its
neighbours' paths in the following frames (the "chain reaction" SMTP models).

Formations (line abreast, column, V, echelon, box/grid, ring, loose cluster) change at timed
transitions (offsets blend with a smoothstep; slots are re-assigned by minimum-cost matching so
UAVs do not cross). Sub-swarms split (half of a group gets its own leader and peels away) and
merge (a group's members join another group's formation).

Example:
    >>> import numpy as np
    >>> cfg = DynamicsConfig(n_uav=(6, 6), n_frames=40)
    >>> traj = simulate_swarm(cfg, np.random.default_rng(0))
    >>> traj.pos.shape, traj.n_uav
    ((40, 6, 3), 6)
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

FORMATIONS: tuple[str, ...] = ("line", "column", "vee", "echelon", "grid", "ring", "cluster")
MAX_CHAIN = 10
"""Chain formations longer than this split into parallel chains."""
# offset (in spacings; right, up, forward) between successive parallel chains
_CHAIN_STEP = {
    "line": (0.5, -0.3, -1.6),
    "column": (1.6, -0.2, 0.5),
    "vee": (0.0, -0.4, -1.4),
    "echelon": (-1.4, -0.2, 0.3),
}


@dataclass
class DynamicsConfig:
    """Swarm dynamics parameters (defaults are the ``synthswarm`` values).

    :func:`~sctmot.sim.scene.make_scene` passes its own ``range_m``, ``spacing`` and ``elevation`` (from the
    wanted sprite sizes, ``spacing_spans`` and the ground/sky draw), so those three ranges only apply to
    direct :func:`simulate_swarm` calls.

    Attributes:
        n_uav: inclusive range of the number of UAVs per sequence.
        n_frames: frames to simulate.
        fps: frame rate.
        substeps: integration steps per frame.
        groups: inclusive range of initial sub-swarms.
        split_prob: probability that a sequence has a split event (group of >= 4 UAVs).
        merge_prob: probability that two groups merge (after a split or from the start).
        enter_prob: probability that each further initial sub-swarm starts outside the view and flies in.
        spacing: inclusive range of slot spacing (metres).
        range_m: inclusive range of the swarm's mean distance from the camera (metres).
        speed: inclusive range of leader cruise speeds (m/s).
        transition_every: inclusive range of seconds between formation transitions.
        transition_time: minimum seconds a transition blends old into new slot offsets.
        transition_speed: slot speed (m/s) during a transition; large re-arrangements take longer.
        max_turn: leader yaw-rate limit (rad/s).
        tau_rank: seconds of reaction delay per slot rank (chain reaction).
        kp: slot position gain (1/s^2).
        kd: slot velocity gain (1/s).
        k_sep: separation gain.
        sep_radius: separation radius as a fraction of the spacing.
        k_ali: alignment gain (1/s).
        k_form: neighbour consensus gain (1/s^2) on slot-relative offsets.
        ali_radius: alignment radius as a multiple of the spacing.
        a_max: follower acceleration limit (m/s^2).
        formations: formations to draw from.
        arena_half_angle: horizontal half-angle (rad) of the arena the leaders steer to stay in.
        arena_depth: relative depth half-range of the arena around ``range_m``.
        elevation: inclusive range (rad) of the swarm's mean elevation above the horizon.
    """

    n_uav: tuple[int, int] = (3, 24)
    n_frames: int = 200
    fps: float = 30.0
    substeps: int = 2
    groups: tuple[int, int] = (1, 2)
    split_prob: float = 0.4
    merge_prob: float = 0.5
    enter_prob: float = 0.5
    spacing: tuple[float, float] = (2.0, 5.0)
    range_m: tuple[float, float] = (25.0, 120.0)
    speed: tuple[float, float] = (2.5, 8.0)
    transition_every: tuple[float, float] = (4.0, 8.0)
    transition_time: float = 1.5
    transition_speed: float = 2.0
    max_turn: float = 0.6
    tau_rank: float = 0.2
    kp: float = 6.0
    kd: float = 4.0
    k_sep: float = 6.0
    sep_radius: float = 0.6
    k_ali: float = 0.8
    k_form: float = 2.0
    ali_radius: float = 1.6
    a_max: float = 12.0
    formations: tuple[str, ...] = FORMATIONS
    arena_half_angle: float = 0.33
    arena_depth: float = 0.3
    elevation: tuple[float, float] = (0.02, 0.3)


@dataclass
class Perturbation:
    """An external push on one UAV (for coupling experiments and tests).

    Attributes:
        uav: index of the pushed UAV.
        frame: first frame (0-based) of the push.
        frames: duration in frames.
        accel: ``(3,)`` acceleration added (m/s^2, world frame).
    """

    uav: int
    frame: int
    frames: int = 5
    accel: tuple[float, float, float] = (0.0, 6.0, 0.0)


@dataclass
class Trajectories:
    """Simulated world-space states, one row per frame.

    Attributes:
        pos: ``(F, N, 3)`` positions (m).
        vel: ``(F, N, 3)`` velocities (m/s).
        acc: ``(F, N, 3)`` accelerations (m/s^2).
        slot: ``(F, N, 3)`` slot reference of each follower (leaders: their own position).
        group: ``(F, N)`` sub-swarm id.
        is_leader: ``(F, N)`` bool.
        settled: ``(F, N)`` bool: the UAV's formation transition ended ``transition_time`` ago and it
            has been in its group for as long (slot-holding tests use these frames).
        formation: ``(F, N)`` index into :data:`FORMATIONS` of the UAV's group formation.
        fps: frame rate.
    """

    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    slot: np.ndarray
    group: np.ndarray
    is_leader: np.ndarray
    settled: np.ndarray
    formation: np.ndarray
    fps: float

    @property
    def n_frames(self) -> int:
        return int(self.pos.shape[0])

    @property
    def n_uav(self) -> int:
        return int(self.pos.shape[1])


# --------------------------------------------------------------------------- formations
def formation_offsets(name: str, n: int, spacing: float, rng: np.random.Generator) -> np.ndarray:
    """Slot offsets ``(n, 3)`` in the leader frame (right, up, back-negative forward); slot 0 is the leader's.

    Chain formations (line, column, V, echelon) longer than :data:`MAX_CHAIN` become several parallel
    chains (ranks behind a line, files beside a column, ...), as large real swarms fly.

    Example:
        >>> (formation_offsets("line", 3, 2.0, np.random.default_rng(0))[:, 0] + 0.0).tolist()
        [0.0, 2.0, -2.0]
    """
    if name in _CHAIN_STEP and n > MAX_CHAIN:
        m = int(np.ceil(n / MAX_CHAIN))
        step = np.asarray(_CHAIN_STEP[name]) * spacing
        parts = [
            formation_offsets(name, len(c), spacing, rng) + step * j
            for j, c in enumerate(np.array_split(np.arange(n), m))
        ]
        return np.concatenate(parts)
    k = np.arange(n)
    side = np.where(k % 2 == 1, 1.0, -1.0)
    rank = (k + 1) // 2
    off = np.zeros((n, 3))
    if name == "line":
        off[:, 0] = side * rank * spacing
    elif name == "column":
        off[:, 2] = -k * spacing
        off[:, 1] = 0.15 * spacing * (k % 2)
    elif name == "vee":
        off[:, 0] = side * rank * spacing * 0.8
        off[:, 2] = -rank * spacing * 0.8
    elif name == "echelon":
        off[:, 0] = k * spacing * 0.75
        off[:, 2] = -k * spacing * 0.75
        off[:, 1] = -k * spacing * 0.1
    elif name == "grid":
        cols = int(np.ceil(np.sqrt(n)))
        r, c = np.divmod(k, cols)
        off[:, 0] = (c - (cols - 1) / 2) * spacing
        off[:, 1] = -r * spacing * 0.6
        off[:, 2] = -r * spacing * 0.6
        off -= off[0]
    elif name == "ring":
        if n > 1:
            radius = max(spacing, spacing * (n - 1) / (2 * np.pi))
            ang = 2 * np.pi * np.arange(n - 1) / (n - 1)
            off[1:, 0] = radius * np.sin(ang)
            off[1:, 1] = radius * np.cos(ang) * 0.7
            off[1:, 2] = -radius * (1 + np.cos(ang) * 0.3)
    elif name == "cluster":
        pts = [np.zeros(3)]
        scale = spacing * max(1.0, np.sqrt(n) * 0.5)
        while len(pts) < n:
            cand = rng.normal(0, scale, 3) * np.array([1.0, 0.5, 0.8])
            if min(np.linalg.norm(cand - p) for p in pts) > spacing * 0.85:
                pts.append(cand)
        off = np.array(pts)
    else:
        raise ValueError(f"unknown formation {name!r}; known: {FORMATIONS}")
    return off


def _assign(current_rel: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """Minimum-distance assignment of members (rows) to slots; member 0 (the leader) keeps slot 0."""
    if len(slots) <= 1:
        return np.zeros(len(slots), np.int64)
    cost = np.linalg.norm(current_rel[1:, None, :] - slots[None, 1:, :], axis=2)
    rows, cols = linear_sum_assignment(cost)
    out = np.zeros(len(slots), np.int64)
    out[1 + rows] = 1 + cols
    return out


# --------------------------------------------------------------------------- leader profiles
@dataclass
class _Profile:
    """Pre-drawn manoeuvre schedule of one leader, sampled per integration step."""

    turn: np.ndarray  # (S,) yaw rate rad/s
    climb: np.ndarray  # (S,) vertical speed m/s
    speed: np.ndarray  # (S,) forward speed m/s


def _profile(rng: np.random.Generator, steps: int, dt: float, speed_range: tuple[float, float]) -> _Profile:
    turn = np.zeros(steps)
    climb = np.zeros(steps)
    speed = np.zeros(steps)
    t = 0
    while t < steps:
        dur = int(rng.uniform(1.0, 3.5) / dt)
        kind = rng.choice(["straight", "turn", "scurve", "climb", "turn"])
        seg = slice(t, min(steps, t + dur))
        n = seg.stop - seg.start
        tt = np.arange(n) * dt
        if kind == "turn":
            turn[seg] = rng.choice([-1, 1]) * rng.uniform(0.2, 0.7)
        elif kind == "scurve":
            period = rng.uniform(1.5, 3.0)
            turn[seg] = rng.uniform(0.4, 0.9) * np.sin(2 * np.pi * tt / period)
        elif kind == "climb":
            climb[seg] = rng.choice([-1, 1]) * rng.uniform(0.8, 2.5) * np.sin(np.pi * tt / max(tt[-1], dt))
        t += dur
    # speed: piecewise-linear ramps between cruise levels
    knots = np.arange(0, steps + int(2.0 / dt), int(2.0 / dt))
    levels = rng.uniform(*speed_range, len(knots))
    speed[:] = np.interp(np.arange(steps), knots, levels)
    # smooth turn/climb so accelerations (and postures) vary continuously
    k = max(1, int(0.4 / dt))
    kernel = np.ones(k) / k
    turn = np.convolve(np.pad(turn, (k, k), mode="edge"), kernel, mode="same")[k:-k]
    climb = np.convolve(np.pad(climb, (k, k), mode="edge"), kernel, mode="same")[k:-k]
    return _Profile(turn=turn, climb=climb, speed=speed)


def _wrap(a: np.ndarray | float) -> np.ndarray | float:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _heading_frame(yaw: float) -> np.ndarray:
    """``(3, 3)`` columns = right, up, forward unit vectors of a leader with heading ``yaw``."""
    fwd = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
    up = np.array([0.0, 1.0, 0.0])
    right = np.cross(up, fwd)
    return np.stack([right, up, fwd], axis=1)


# --------------------------------------------------------------------------- simulation
@dataclass
class _Group:
    leader: int
    members: list[int]
    formation: str
    offsets: np.ndarray  # (len(members), 3) target offsets, row per member
    prev_offsets: np.ndarray
    blend_start: int
    next_transition: int
    profile: int
    leaving: bool = False
    since: int = 0
    blend_time: float = 1.0
    bias_turn: float = 0.0  # extra yaw rate (rad/s) until ``bias_until``: a split-off group peels away
    bias_until: int = -1
    turn_rate: float = 0.0
    slot_rank: np.ndarray = field(default_factory=lambda: np.zeros(0))


def simulate_swarm(
    cfg: DynamicsConfig,
    rng: np.random.Generator,
    perturb: Perturbation | None = None,
    n_uav: int | None = None,
    range_m: float | None = None,
    spacing: float | None = None,
    elevation: float | None = None,
) -> Trajectories:
    """Simulate one sequence of swarm flight.

    All random draws happen before integration, so a :class:`Perturbation` changes nothing but the
    physics that follows it (the coupling test relies on this).

    Args:
        cfg: dynamics parameters.
        rng: random generator (consumed deterministically).
        perturb: optional external push on one UAV.
        n_uav: override the number of UAVs (otherwise drawn from ``cfg.n_uav``).
        range_m: override the swarm's mean range (the renderer picks it from the wanted sprite sizes).
        spacing: override the slot spacing (metres).
        elevation: override the swarm's mean elevation (rad) above the horizon.

    Returns:
        The per-frame states.
    """
    dt = 1.0 / (cfg.fps * cfg.substeps)
    steps = cfg.n_frames * cfg.substeps
    n = int(n_uav if n_uav is not None else rng.integers(cfg.n_uav[0], cfg.n_uav[1] + 1))
    n_groups = int(min(n, rng.integers(cfg.groups[0], cfg.groups[1] + 1)))
    spacing_draw = rng.uniform(*cfg.spacing) * float(np.clip(np.sqrt(6.0 / n), 0.45, 1.0))
    spacing = float(spacing if spacing is not None else spacing_draw)
    r_draw = np.exp(rng.uniform(np.log(cfg.range_m[0]), np.log(cfg.range_m[1])))
    r_mean = float(range_m if range_m is not None else r_draw)
    spacing = min(spacing, 0.45 * r_mean / np.sqrt(n))  # the whole swarm fits a view at its range
    elev_draw = rng.uniform(*cfg.elevation)
    elev = float(elevation if elevation is not None else elev_draw)
    max_groups = n_groups + 2
    vscale = float(np.clip(r_mean / 60.0, 0.35, 1.5))  # image-plane speeds stay plausible at every range
    speeds = (cfg.speed[0] * vscale, cfg.speed[1] * vscale)
    profiles = [_profile(rng, steps, dt, speeds) for _ in range(max_groups)]
    form_draws = rng.integers(0, len(cfg.formations), size=64)
    trans_draws = rng.uniform(*cfg.transition_every, size=64)
    cluster_rng = np.random.default_rng(rng.integers(1 << 31))
    fd = itertools.count()  # draw k uses form_draws[k % 64]: the first 64 as before, then they repeat

    # initial groups: members split evenly, centres spread around the arena centre
    sizes = np.full(n_groups, n // n_groups)
    sizes[: n % n_groups] += 1
    yaw0 = rng.uniform(0.6, 2.5) * rng.choice([-1, 1])
    centre = np.array([r_mean * np.sin(rng.uniform(-0.1, 0.1)), r_mean * np.tan(elev), r_mean])
    pos = np.zeros((n, 3))
    vel = np.zeros((n, 3))
    yaw = np.zeros(n)
    groups: list[_Group] = []
    start = 0

    def new_group(members: list[int], leader: int, prof: int, t: int) -> _Group:
        name = cfg.formations[form_draws[next(fd) % 64]]
        offs = formation_offsets(name, len(members), spacing, cluster_rng)
        g = _Group(leader, members, name, offs, offs.copy(), -(10**9), t + int(trans_draws[next(fd) % 64] / dt), prof)
        g.since = t
        return g

    for gi, size in enumerate(sizes):
        members = list(range(start, start + int(size)))
        start += int(size)
        g = new_group(members, members[0], gi, 0)
        gyaw = yaw0 + rng.uniform(-0.4, 0.4)
        jitter = np.array([rng.uniform(-1, 1), rng.uniform(-0.4, 0.4), rng.uniform(-0.5, 0.5)]) * spacing * 4 * gi
        gc = centre + jitter
        if gi > 0 and rng.random() < cfg.enter_prob:  # a late sub-swarm starts outside the view and flies in
            side = rng.choice([-1.0, 1.0])
            ang = side * rng.uniform(0.5, 0.7)
            gc = np.array([r_mean * np.sin(ang), centre[1] + jitter[1], r_mean * np.cos(ang)])
            gyaw = float(np.arctan2(centre[0] - gc[0], centre[2] - gc[2]))
        frame = _heading_frame(gyaw)
        pos[members] = gc + g.offsets @ frame.T
        vel[members] = frame[:, 2] * profiles[gi].speed[0]
        yaw[members] = gyaw
        groups.append(g)

    split_at = int(rng.uniform(0.2, 0.45) * steps) if rng.random() < cfg.split_prob else -1
    merge_at = int(rng.uniform(0.6, 0.85) * steps) if rng.random() < cfg.merge_prob else -1
    split_yaw = rng.choice([-1, 1]) * rng.uniform(0.5, 1.0)
    split_leaves = bool(rng.random() < 0.4)
    next_profile = n_groups

    hist_pos = np.zeros((steps + 1, n, 3))
    hist_vel = np.zeros((steps + 1, n, 3))
    hist_yaw = np.zeros((steps + 1, n))
    out_pos = np.zeros((cfg.n_frames, n, 3))
    out_vel = np.zeros_like(out_pos)
    out_acc = np.zeros_like(out_pos)
    out_slot = np.zeros_like(out_pos)
    out_group = np.zeros((cfg.n_frames, n), np.int64)
    out_leader = np.zeros((cfg.n_frames, n), bool)
    out_settled = np.zeros((cfg.n_frames, n), bool)
    out_form = np.zeros((cfg.n_frames, n), np.int64)
    prev_slot = np.zeros((n, 3))
    prev_slot_vel = np.zeros((n, 3))
    ff = np.zeros((n, 3))
    settle_steps = int(cfg.transition_time / dt)
    arena_c = np.array([0.0, r_mean * np.tan(elev), r_mean])

    hist_pos[0], hist_vel[0], hist_yaw[0] = pos, vel, yaw
    for step in range(steps):
        # ---- events
        if step == split_at:
            big = max(groups, key=lambda g: len(g.members))
            if len(big.members) >= 4 and next_profile < max_groups:
                rel = (pos[big.members] - pos[big.leader]) @ _heading_frame(yaw[big.leader])
                side = rel[:, 0] > np.median(rel[:, 0])
                side[0] = False
                away = [m for m, s in zip(big.members, side, strict=True) if s]
                if 2 <= len(away) <= len(big.members) - 2:
                    stay = [m for m in big.members if m not in away]
                    lead = max(away, key=lambda m: rel[big.members.index(m), 2])
                    away = [lead] + [m for m in away if m != lead]
                    ng = new_group(away, lead, next_profile, step)
                    ng.leaving = split_leaves
                    ng.bias_turn, ng.bias_until = split_yaw / 1.5, step + int(1.5 / dt)
                    next_profile += 1
                    groups.append(ng)
                    _regroup(big, stay, pos, yaw, spacing, cluster_rng, step, cfg, dt, form_draws, fd)
                    _reassign(ng, pos, yaw, cfg)
        if step == merge_at and len(groups) >= 2:
            src = groups[-1]
            dst = groups[0]
            groups.remove(src)
            _regroup(dst, dst.members + src.members, pos, yaw, spacing, cluster_rng, step, cfg, dt, form_draws, fd)
        for g in groups:
            if step >= g.next_transition:
                g.prev_offsets = _blended(g, step, cfg, dt)
                g.formation = cfg.formations[form_draws[next(fd) % 64]]
                new = formation_offsets(g.formation, len(g.members), spacing, cluster_rng)
                rel = (pos[g.members] - pos[g.leader]) @ _heading_frame(yaw[g.leader])
                g.offsets = new[_assign(rel, new)]
                g.blend_start = step
                g.blend_time = _blend_time(g, cfg)
                g.next_transition = step + int(trans_draws[next(fd) % 64] / dt)

        # ---- leaders: kinematic flight along their profile, steering back into the arena
        acc = np.zeros((n, 3))
        for g in groups:
            lead = g.leader
            pr = profiles[g.profile]
            p = pos[lead]
            to_c = arena_c - p
            desired = np.arctan2(to_c[0], to_c[2])
            ahead = p + vel[lead] * 2.0  # steer on where the leader will be in 2 s (big formations turn slowly)
            ang = np.arctan2(ahead[0], ahead[2])
            depth = (ahead[2] - r_mean) / (cfg.arena_depth * r_mean)
            if g.leaving:  # a leaving sub-swarm heads out sideways (and a little away from the camera)
                desired = np.sign(p[0] - arena_c[0]) * 1.1
                wt = 0.5
            else:  # blend from the manoeuvre profile to steering back as the leader leaves the arena
                wt = min(1.0, 2 * max(0.0, abs(ang) / cfg.arena_half_angle - 0.7) + 2 * max(0.0, abs(depth) - 0.8))
            turn = (1 - wt) * pr.turn[step] + wt * 1.5 * float(_wrap(desired - yaw[lead]))
            speed = pr.speed[step] * (1 - 0.4 * wt * (not g.leaving))
            if step < g.bias_until:
                turn, wt = g.bias_turn, 1.0
            # a formation of extent R turning at w needs about w (v + w R) of acceleration at its edge
            extent = float(np.linalg.norm(g.offsets, axis=1).max(initial=0.0))
            w_max = min(cfg.max_turn, 0.3 * cfg.a_max / (pr.speed[step] + cfg.max_turn * extent))
            # ... and a change of turn rate w' needs about w' R: slew-limit the yaw rate as well
            a_max_w = min(1.0, 0.15 * cfg.a_max / max(extent, 1.0))
            dw = min(max(turn, -w_max), w_max) - g.turn_rate
            g.turn_rate += min(max(dw, -a_max_w * dt), a_max_w * dt)
            yaw[lead] += g.turn_rate * dt
            climb = pr.climb[step] - 0.5 * (p[1] - arena_c[1]) * (not g.leaving)
            v_new = speed * np.array([np.sin(yaw[lead]), 0.0, np.cos(yaw[lead])])
            v_new[1] = climb
            # the leader's velocity follows the commanded one with a 0.3 s lag (bounded acceleration)
            a_cmd = (v_new - vel[lead]) / 0.3
            acc[lead] = a_cmd * min(1.0, cfg.a_max / max(float(np.linalg.norm(a_cmd)), 1e-9))
            vel[lead] = vel[lead] + acc[lead] * dt

        # ---- followers: second-order slot tracking + separation + alignment
        slot = pos.copy()
        gid = np.zeros(n, np.int64)
        for k, g in enumerate(groups):
            mem = np.asarray(g.members)
            gid[mem] = k
            offs = _blended(g, step, cfg, dt)  # (M, 3)
            ranks = np.ceil(np.linalg.norm(offs, axis=1) / spacing - 1e-6)
            lag = np.minimum(step, (ranks * cfg.tau_rank / dt).astype(np.int64))  # (M,) steps of reaction delay
            h = step - lag
            lp, lv, ly = hist_pos[h, g.leader], hist_vel[h, g.leader], hist_yaw[h, g.leader]  # (M, 3), (M,)
            fwd = np.stack([np.sin(ly), np.zeros_like(ly), np.cos(ly)], axis=1)
            right = np.stack([np.cos(ly), np.zeros_like(ly), -np.sin(ly)], axis=1)
            rotated = right * offs[:, :1] + offs[:, 1:2] * np.array([0.0, 1.0, 0.0]) + fwd * offs[:, 2:]
            slot[mem] = lp + lv * (lag[:, None] * dt) + rotated
            slot[g.leader] = pos[g.leader]
        slot_vel = (slot - prev_slot) / dt if step else np.zeros_like(slot)
        slot_acc = (slot_vel - prev_slot_vel) / dt if step > 1 else np.zeros_like(slot)
        # feed-forward of the slot's acceleration, low-passed (0.15 s): finite differences of the delayed,
        # extrapolated reference are spiky whenever the leader's acceleration changes
        ff += (np.minimum(np.maximum(slot_acc, -cfg.a_max), cfg.a_max) - ff) * min(1.0, dt / 0.15)
        prev_slot, prev_slot_vel = slot.copy(), slot_vel.copy()
        sq = (pos * pos).sum(1)
        dist = np.sqrt(np.maximum(sq[:, None] + sq[None, :] - 2 * pos @ pos.T, 0.0)) + np.eye(n) * 1e9  # (N, N)
        r_sep = cfg.sep_radius * spacing
        c_sep = np.maximum(1.0 - dist / r_sep, 0.0) / dist  # weight of unit vector (p_i - p_j) / d_ij
        sep = (pos * c_sep.sum(1, keepdims=True) - c_sep @ pos) * (cfg.k_sep * spacing)
        near = ((dist < cfg.ali_radius * spacing) & (gid[:, None] == gid[None, :])).astype(np.float64)
        cnt = near.sum(1, keepdims=True)
        has = cnt > 0
        # alignment to the neighbours' mean velocity, and consensus on slot-relative offsets
        # (a displaced neighbour pulls you along)
        e = pos - slot
        mean_v = np.where(has, near @ vel / np.maximum(cnt, 1), vel)
        mean_e = np.where(has, near @ e / np.maximum(cnt, 1), e)
        ali = cfg.k_ali * (mean_v - vel) + cfg.k_form * (mean_e - e)
        a_f = ff + cfg.kp * (slot - pos) + cfg.kd * (slot_vel - vel) + sep + ali
        pushing = perturb is not None and perturb.frame <= step // cfg.substeps < perturb.frame + perturb.frames
        if pushing:
            a_f[perturb.uav] += np.asarray(perturb.accel)
        norm = np.linalg.norm(a_f, axis=1, keepdims=True)
        a_f = a_f * np.minimum(1.0, cfg.a_max / np.maximum(norm, 1e-9))
        is_lead = np.zeros(n, bool)
        for g in groups:
            is_lead[g.leader] = True
        follower = ~is_lead
        acc[follower] = a_f[follower]
        if pushing and is_lead[perturb.uav]:
            vel[perturb.uav] += np.asarray(perturb.accel) * dt
        vel[follower] += acc[follower] * dt
        pos += vel * dt
        # follower yaw follows its velocity heading (used as the leader yaw after a split)
        fy = np.arctan2(vel[:, 0], vel[:, 2])
        yaw[follower] = fy[follower]
        hist_pos[step + 1], hist_vel[step + 1], hist_yaw[step + 1] = pos, vel, yaw

        if (step + 1) % cfg.substeps == 0:
            f = step // cfg.substeps
            out_pos[f], out_vel[f], out_acc[f], out_slot[f] = pos, vel, acc, slot
            for g in groups:
                busy = g.blend_start + int(g.blend_time / dt) + settle_steps
                settled = step > busy and (step - g.since > settle_steps)
                out_group[f, g.members] = g.profile
                out_leader[f, g.leader] = True
                out_settled[f, g.members] = settled and not g.leaving
                out_form[f, g.members] = FORMATIONS.index(g.formation)
    return Trajectories(out_pos, out_vel, out_acc, out_slot, out_group, out_leader, out_settled, out_form, cfg.fps)


def _blended(g: _Group, step: int, cfg: DynamicsConfig, dt: float) -> np.ndarray:
    """Slot offsets of a group at ``step`` (smoothstep blend during a transition)."""
    u = min(max((step - g.blend_start) * dt / g.blend_time, 0.0), 1.0)
    w = u * u * (3 - 2 * u)
    return (1 - w) * g.prev_offsets + w * g.offsets


def _reassign(g: _Group, pos: np.ndarray, yaw: np.ndarray, cfg: DynamicsConfig) -> None:
    rel = (pos[g.members] - pos[g.leader]) @ _heading_frame(yaw[g.leader])
    g.offsets = g.offsets[_assign(rel, g.offsets)]
    g.prev_offsets = rel
    g.blend_start = g.since
    g.blend_time = _blend_time(g, cfg)


def _blend_time(g: _Group, cfg: DynamicsConfig) -> float:
    move = float(np.linalg.norm(g.offsets - g.prev_offsets, axis=1).max(initial=0.0))
    return max(cfg.transition_time, 1.5 * move / cfg.transition_speed)


def _regroup(
    g: _Group,
    members: list[int],
    pos: np.ndarray,
    yaw: np.ndarray,
    spacing: float,
    rng: np.random.Generator,
    step: int,
    cfg: DynamicsConfig,
    dt: float,
    form_draws: np.ndarray,
    fd,
) -> None:
    """Give group ``g`` a new member list and formation, blending from where members are now."""
    g.members = [g.leader] + [m for m in members if m != g.leader]
    g.formation = cfg.formations[form_draws[next(fd) % 64]]
    g.offsets = formation_offsets(g.formation, len(g.members), spacing, rng)
    g.since = step
    _reassign(g, pos, yaw, cfg)
    g.next_transition = step + int(cfg.transition_every[1] / dt)
