"""The bed asleep while no rock body is near it, and flights at a large step (runs inside YADE).

Following fragments to rest means simulating their flights and their run-out on the apron:
seconds of simulated time, a million steps at the contact time step, each paying for every
bed sphere (8,787 spheres of a D/10 bed: 8 to 20 ms a step here). Once the impact is over the
bed has nothing left to do until a body comes back to it. :class:`SleepControl`:

* **puts the bed to sleep** (at a monitor check) when no replacement is pending, the bed is
  quiet (the kinetic energy of its spheres below its top under ``quiet_fraction``, 1e-3, of
  the block's at impact: a few slow grains may still move, and ejecta may be in the air; they
  sleep where they are) and every rock body that is not at
  rest is far from the bed: it cannot reach a bed sphere within ``wake_steps`` contact steps
  (:func:`time_to_cover_s`, under gravity). Asleep, the bed spheres do not move
  (``dynamic = False``, velocity zero) and take part in no contact (their interactions are
  cleared and their mask is 0: measured on that bed, a step then costs 0.7 ms instead of 21);
  the rock bodies at rest sleep with it (``dynamic = False``), keeping their contacts;
* while the bed sleeps, before every step: if any awake rock body could reach the bed or a
  sleeping rock body within ``wake_steps`` contact steps, everything **wakes** (the bed's
  masks back, its contacts rebuilt by the collider from the spheres' positions; the sleepers
  at rest); otherwise, if every awake rock body is airborne (no real contact), the time step
  is a **flight step** (:func:`flight_step_s`: no body covers half its gap to anything, the
  apron's top and the other rocks included, in one step), else the contact step.

What it changes against stepping everything at the contact step: the bed's and the resting
bodies' residual motion (slower than the rest speed) stops while they sleep, the bed's shear
forces are rebuilt from zero when it wakes, and a resting body's kinetic energy when it is put
to sleep is booked as ``sleep_losses_j`` in the energy budget. Measured in docs/scenes.md
("Sleep and flights").
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree
from yade import Vector3

from .breakage.energy import body_kinetic_energy_j, vec
from .bulk import Coordinates
from .run_end import fastest_point_speed_m_per_s
from .timestep import set_timestep

#: largest flight step (s): the VTK frames and the monitor's checks stay frequent
MAX_FLIGHT_STEP_S = 2e-3
#: bed spheres summed between two looks at the partial kinetic energy (SleepControl._bed_moving)
BED_KE_CHUNK = 64


def time_to_cover_s(gap_m: float, speed_m_per_s: float, accel_m_per_s2: float) -> float:
    """Shortest time (s) in which a body at ``speed_m_per_s``, accelerating at most at
    ``accel_m_per_s2``, can cover ``gap_m``: the root of gap = v t + a t^2 / 2."""
    if gap_m <= 0.0:
        return 0.0
    v = max(speed_m_per_s, 0.0)
    if accel_m_per_s2 <= 0.0:
        return gap_m / v if v > 0 else math.inf
    return 2.0 * gap_m / (v + math.sqrt(v * v + 2.0 * accel_m_per_s2 * gap_m))


def flight_step_s(gaps_m, speeds_m_per_s, g_m_per_s2: float, fraction: float = 0.5) -> float:
    """``fraction`` of the shortest time in which any airborne body could cover its gap
    (:func:`time_to_cover_s`), at most :data:`MAX_FLIGHT_STEP_S`."""
    t = min((time_to_cover_s(g, v, g_m_per_s2) for g, v in zip(gaps_m, speeds_m_per_s)), default=math.inf)
    return min(fraction * t, MAX_FLIGHT_STEP_S)


#: label of the scene's per-step PyRunner that calls the control (dead while the bed is awake)
RUNNER_LABEL = "sleep_runner"

class SleepControl:
    """The bed's sleep and the flights of a rockfall run (module doc). ``check()`` at every
    monitor check; ``__call__()`` every step (a PyRunner)."""

    def __init__(self, params: dict, registry, O, bed_ids: dict, z_top_m: float, keeper=None, breakage=None,
                 wake_steps: float = 50.0, quiet_fraction: float = 1e-3):
        self.O = O
        self.params = params
        self.registry = registry
        self.keeper = keeper
        self.breakage = breakage
        self.free_bed = list(bed_ids["free"])
        self.all_bed = list(bed_ids["spheres"])
        self.z_top_m = float(z_top_m)
        self.bed_half_m = params["bed"]["extent_m"] / 2.0
        self.g = float(params.get("gravity_m_per_s2", 9.81))
        self.rest_speed = float(params["end"]["rest_speed_m_per_s"])
        self.wake_steps = float(wake_steps)
        #: the bed is quiet once its kinetic energy is below this fraction of the block's at impact
        self.quiet_fraction = float(quiet_fraction)
        self.ke0_j = 0.5 * float(params["impact_velocity_m_per_s"]) ** 2 * math.fsum(
            registry[i].mass_kg for i in registry.ids())
        self.bed_asleep = False
        self.asleep_rocks: list[int] = []
        self.contact_dt_s = None
        self.in_flight = False
        self.naps = 0
        self.asleep_steps = 0
        self.flight_steps = 0
        self.asleep_time_s = 0.0
        self.sleep_losses_j = 0.0
        self._radius: dict[int, float] = {}
        self._mask = None
        self.tree = None
        self.bed_r = None                 # the bed spheres' radii (m), at the first tree
        self._all_bed_xyz = Coordinates(O, self.all_bed)   # their positions, one C++ pass an axis
        self._free_xyz = Coordinates(O, self.free_bed)
        # the free spheres' m / 2 (kg), radii (m) and order from the bed's centre out, at the first ask
        self._free_half_m = self._free_r = self._free_order = None
        self.refusals: dict[str, int] = {}     # why the bed did not sleep at a check, counted

    @property
    def active(self) -> bool:
        """True while the bed sleeps (the control then owns the time step)."""
        return self.bed_asleep

    # ------------------------------------------------------------------ geometry
    def _bounding_radius(self, bid) -> float:
        r = self._radius.get(bid)
        if r is None:
            b = self.O.bodies[bid]
            local = self.registry[bid].extra.get("local_vertices")
            if local is not None:
                r = float(np.sqrt((np.asarray(local, dtype=float) ** 2).sum(axis=1)).max())
            elif hasattr(b.shape, "v"):
                r = max(float(v.norm()) for v in b.shape.v)
            else:
                r = float(b.shape.radius)
            self._radius[bid] = r
        return r

    def _build_tree(self) -> None:
        if self.bed_r is None:
            bodies = self.O.bodies
            self.bed_r = np.array([bodies[i].shape.radius for i in self.all_bed], dtype=float)
        xyz = self._all_bed_xyz
        self.bed_xyz = np.array([xyz.axis(k) for k in range(3)], dtype=float).T.reshape(-1, 3)
        self.tree = cKDTree(self.bed_xyz) if len(self.bed_xyz) else None

    def _bed_gap(self, p, r) -> float:
        if self.tree is None:
            return math.inf
        dist, idx = self.tree.query(p, k=min(8, len(self.bed_r)))
        return float(np.min(np.atleast_1d(dist) - self.bed_r[np.atleast_1d(idx)])) - r

    def gaps_m(self, awake: list, sleepers: list, ground: bool) -> list:
        """Gap (m) of each awake rock body to the bed's spheres (the eight nearest centres) and to
        the other rock bodies (awake or ``sleepers``), each rock body bounded by its bounding
        sphere; with ``ground``, also to the apron's top outside the bed and to the slabs' inner
        faces within the bed's depth."""
        bodies = self.O.bodies
        ids = awake + sleepers
        pos = np.array([vec(bodies[i].state.pos) for i in ids], dtype=float).reshape(-1, 3)
        rad = np.array([self._bounding_radius(i) for i in ids], dtype=float)
        out = []
        for k in range(len(awake)):
            p, r = pos[k], rad[k]
            gap = self._bed_gap(p, r)
            if ground:
                inside = abs(p[0]) < self.bed_half_m and abs(p[1]) < self.bed_half_m
                if not inside:
                    gap = min(gap, p[2] - r - self.z_top_m)
                elif p[2] - r < self.z_top_m:
                    gap = min(gap, self.bed_half_m - max(abs(p[0]), abs(p[1])) - r)
            if len(ids) > 1:
                others = np.delete(np.arange(len(ids)), k)
                gap = min(gap, float(np.min(np.linalg.norm(pos[others] - p, axis=1) - rad[others])) - r)
            out.append(max(gap, 0.0))
        return out

    # ------------------------------------------------------------------ state
    def _touching(self, bid) -> bool:
        return any(i.isReal for cid in self.registry.contact_ids(bid) for i in self.O.bodies[cid].intrs())

    def _in_domain(self):
        return [i for i in self.registry.ids() if not (self.keeper is not None and self.keeper.is_parked(i))]

    def _near(self, awake, sleepers) -> bool:
        """Whether an awake body could reach the bed or a sleeper within ``wake_steps`` contact steps."""
        gaps = self.gaps_m(awake, sleepers, ground=False)
        limit = self.wake_steps * self.contact_dt_s
        return any(time_to_cover_s(gp, self.O.bodies[i].state.vel.norm(), self.g) < limit
                   for i, gp in zip(awake, gaps))

    def check(self) -> bool:
        """At a monitor check: put the bed to sleep if the module doc's conditions hold; True if it did."""
        if self.bed_asleep or (self.breakage is not None and self.breakage.replacement_pending()):
            return self._refused("pending")
        awake, resting = [], []
        for bid in self._in_domain():
            s = self.O.bodies[bid].state
            slow = fastest_point_speed_m_per_s(s, self.registry[bid].d_eq_m) < self.rest_speed
            (resting if slow and self._touching(bid) else awake).append(bid)
        if not awake:
            return self._refused("all_at_rest")  # the run is about to end
        self.contact_dt_s = float(self.O.dt)
        if self._bed_moving():
            return self._refused("bed_moving")   # asked first: it needs no tree of the bed
        self._build_tree()
        if self._near(awake, resting):
            return self._refused("near_bed")
        self._sleep(resting)
        return True

    def _bed_moving(self) -> bool:
        """Whether the kinetic energy of the ground proper (the bed spheres whose bottom is below the
        bed's top: ejecta in the air are left out, they sleep where they are and fall on when it
        wakes) is at or above ``quiet_fraction`` of the block's at impact.

        The same answer as comparing the whole sum with the threshold, at less cost: the spheres are
        summed from the impact point outward, :data:`BED_KE_CHUNK` at a time, and the answer is yes
        as soon as a partial sum reaches the threshold (the terms are not negative and ``math.fsum``
        is correctly rounded, so the whole sum cannot be smaller). Each sphere's m / 2 and radius are
        read once (they do not change), the heights in one C++ pass."""
        bodies, top = self.O.bodies, self.z_top_m
        if self._free_half_m is None:
            self._free_half_m = [0.5 * bodies[i].state.mass for i in self.free_bed]
            self._free_r = [bodies[i].shape.radius for i in self.free_bed]
            x, y = (np.array(self._free_xyz.axis(k), dtype=float) for k in (0, 1))
            self._free_order = np.argsort(np.hypot(x, y), kind="stable").tolist()
        threshold = self.quiet_fraction * self.ke0_j
        z, half_m, r, ids, order = self._free_xyz.axis(2), self._free_half_m, self._free_r, self.free_bed, self._free_order
        terms = []
        for start in range(0, len(order), BED_KE_CHUNK):
            for k in order[start:start + BED_KE_CHUNK]:
                if z[k] - r[k] <= top:
                    terms.append(half_m[k] * bodies[ids[k]].state.vel.squaredNorm())
            if math.fsum(terms) >= threshold:
                return True
        return math.fsum(terms) >= threshold    # no sphere (an empty bed): the whole, empty, sum

    def _refused(self, why: str) -> bool:
        self.refusals[why] = self.refusals.get(why, 0) + 1
        return False

    def _sleep(self, resting) -> None:
        bodies = self.O.bodies
        zero = Vector3(0.0, 0.0, 0.0)
        self._mask = {i: bodies[i].mask for i in self.all_bed}
        bed = set(self.all_bed)
        for i in [i for i in self.O.interactions.all(False) if i.id1 in bed and i.id2 in bed]:
            self.O.interactions.erase(i.id1, i.id2)
        for i in self.all_bed:
            b = bodies[i]
            b.dynamic = False
            b.state.vel, b.state.angVel = zero, zero
            b.mask = 0
        for i in resting:
            b = bodies[i]
            self.sleep_losses_j += body_kinetic_energy_j(b)
            b.dynamic = False
            b.state.vel, b.state.angVel, b.state.angMom = zero, zero, zero
        self.asleep_rocks = list(resting)
        self.bed_asleep = True
        self.naps += 1
        self._runner_alive(True)

    def _wake(self) -> None:
        bodies = self.O.bodies
        fixed = set(self.all_bed) - set(self.free_bed)
        for i in self.all_bed:
            bodies[i].mask = self._mask[i]
            bodies[i].dynamic = i not in fixed
        for i in self.asleep_rocks:
            if i in self.registry:
                bodies[i].dynamic = True
        self.asleep_rocks = []
        self.bed_asleep = self.in_flight = False
        self._runner_alive(False)
        self.O.dt = self.contact_dt_s
        set_timestep(self.O, self.params, self.registry)     # the contact step at today's speeds

    def _runner_alive(self, alive: bool) -> None:
        """The per-step runner (label ``sleep_runner``) runs only while the bed sleeps: awake it does
        nothing, and each call of a PyRunner costs about 40 us of YADE's string execution."""
        r = next((e for e in self.O.engines if getattr(e, "label", "") == RUNNER_LABEL), None)
        if r is not None:
            r.dead = not alive

    def __call__(self) -> None:
        """Every step: while the bed sleeps, wake everything or set the step (module doc)."""
        if not self.bed_asleep:
            return
        if self.keeper is not None:
            self.keeper.update()
        sleepers = [i for i in self.asleep_rocks if i in self.registry]
        awake = [i for i in self._in_domain() if i not in sleepers]
        if not awake:
            self._wake()
            return
        if self._near(awake, sleepers):
            self._wake()
            return
        airborne = not any(self._touching(i) for i in awake)
        dt = self.contact_dt_s
        if airborne:
            speeds = [self.O.bodies[i].state.vel.norm() for i in awake]
            dt = max(flight_step_s(self.gaps_m(awake, sleepers, ground=True), speeds, self.g), self.contact_dt_s)
        self.in_flight = airborne and dt > self.contact_dt_s
        self.O.dt = dt
        self.asleep_steps += 1
        self.flight_steps += int(self.in_flight)
        self.asleep_time_s += dt

    def summary(self) -> dict:
        return {"naps": self.naps, "asleep_steps": self.asleep_steps, "flight_steps": self.flight_steps,
                "asleep_time_s": self.asleep_time_s, "sleep_losses_j": self.sleep_losses_j,
                "refusals": dict(self.refusals)}
