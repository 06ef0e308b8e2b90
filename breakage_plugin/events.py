"""Stressing events of rock bodies and their mass-specific energy (pure Python + numpy, no yade).

Definition used by the breakage callback (docs/breakage-callback.md):

* The loading power of one contact c on rock body b is the normal contact
  force on b times the approach velocity of the two surfaces at the contact
  point, ``P_c = F_on_b . (v_other(c) - v_b(c))`` with ``v_k(c) = v_k + w_k x
  (c - x_k)``. It is > 0 while the overlap grows (work stored in the contact)
  and < 0 while it shrinks. Only normal forces count (shear work is mostly
  frictional dissipation).
* The contact's work is shared between the two bodies by their compliance,
  as two springs in series: body b takes ``E_other / (E_b + E_other)`` of it
  (:func:`stiffness_share`); a fixed body (an anvil) counts as rigid, so b takes
  all of it; two rocks of one lithology take half each.
* A stressing event of b starts when it has loaded contacts. Its net loading
  work ``W(t) = sum_c share_c * int F_c du_c`` is the elastic energy stored in
  b's contacts since the event started; it is integrated with the trapezoid
  rule in displacement: between two samples, dW = share * (F_prev + F_now)/2 *
  du, du the approach of the contact surfaces. YADE integrates by leapfrog: at
  a sample after step n the contact force is F(x_n) and the velocity is
  v(n + 1/2), which already moves x_n to x_{n+1}; so du is built from the
  velocities that moved the bodies between the two force samples (for a
  callback every step, du = v(n - 1/2) dt exactly; for a period of N steps,
  the velocity is interpolated). Using F . v at the sample instead (a lag of
  one step) underestimates W by about (pi/2) / (steps per quarter period).
* Two rules for where an event ends and what its energy is (:data:`EVENT_RULES`):

  - ``"impact"`` (default): one impact, one event. The impact is over once b no longer
    moves into the ground: its velocity along the direction it had at the event's first
    contact has fallen below ``speed_fraction`` (10 %) of that speed (it has stopped, or
    turned away, or rebounds). From then on the event ends when b has lost all its
    contacts, or when its net stored work W has fallen to ``end_fraction`` (10 %) of its
    peak at a sample where no contact took load. Before then it stays open, through
    moments without contacts too: a block plunging into a bed of coarse particles loses
    them all for a moment each time the particle it pushes flies off. Its energy is the loading
    work L: the work of the contact forces on b while each contact's overlap grows,
    summed over b's contacts for the whole impact (Ansys Rocky's impact energy, "the
    energy accumulated during loading in a collision, the period in which the overlap
    increases"). A block sinking into a granular bed loads many bed contacts one after
    the other; all of them belong to its one impact.
  - ``"first_drop"``: the event ends at the first sample where W has fallen below
    ``(1 - end_drop)`` (90 %) of its peak, or b has lost all its contacts; its energy
    is the peak of W. One contact is one event (LIGGGHTS-PFM takes the energy at
    first touch); an impact into a bed is cut into many sub-events.

  For one contact that loads and unloads once, L = peak W (both rules agree). The
  event's specific energy ``E = energy / m_b`` (J/kg) enters paper Eq. 7 as E.
  Hand check: a rock of mass m dropped at speed v onto a fixed rigid slab
  stores its whole normal kinetic energy at maximum compression, so
  E = v**2 / 2; a heavy ball of kinetic energy K crushing a light particle on
  an anvil gives E ~ K / m_particle (the drop-weight convention).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the event rules (see the module docstring); the first is the default
EVENT_RULES = ("impact", "first_drop")
DEFAULT_EVENT_RULE = "impact"
#: "first_drop": fraction of the peak stored work that must be released before an event ends
DEFAULT_END_DROP = 0.1
#: "impact": the event ends when the stored work has fallen to this fraction of its peak
DEFAULT_END_FRACTION = 0.1
#: "impact": ... and the body's speed into the ground is below this fraction of its speed at first contact
DEFAULT_SPEED_FRACTION = 0.1


def stiffness_share(young_self_pa: float, young_other_pa: float, other_fixed: bool = False) -> float:
    """Share of a contact's loading work taken by the body of modulus ``young_self_pa``.

    Two elastic bodies pressed together deform like springs in series, each in
    proportion to its compliance 1/E: the share of body b is
    E_other / (E_b + E_other). A fixed body is rigid (share 1 for b).
    """
    if other_fixed:
        return 1.0
    if not (young_self_pa > 0 and young_other_pa > 0):
        raise ValueError(f"young moduli must be > 0, got {young_self_pa!r}, {young_other_pa!r}")
    return float(young_other_pa) / (float(young_self_pa) + float(young_other_pa))


def point_velocity(vel, ang_vel, pos, point) -> np.ndarray:
    """Velocity (m/s) of the material point ``point`` of a rigid body: v + w x (point - pos)."""
    vel = np.asarray(vel, dtype=float)
    return vel + np.cross(np.asarray(ang_vel, dtype=float), np.asarray(point, dtype=float) - np.asarray(pos, dtype=float))


def loading_power_w(force_on_body_n, v_body_at_c, v_other_at_c) -> float:
    """Loading power (W) of one contact: F_on_body . (v_other(c) - v_body(c)); > 0 while overlap grows."""
    f = np.asarray(force_on_body_n, dtype=float)
    return float(f @ (np.asarray(v_other_at_c, dtype=float) - np.asarray(v_body_at_c, dtype=float)))


@dataclass
class ContactSample:
    """One contact of a rock body at one callback sample."""

    other_id: int
    force_n: float              # magnitude of the normal force on the body (N)
    approach_m_per_s: float     # (v_other(c) - v_body(c)) . F_on_body / |F| (> 0 while overlap grows)
    share: float                # the body's share of the contact's work (stiffness_share)
    point: tuple                # contact point (m)
    other_body_id: int = -1     # the rock body on the other side, where the engine gives it (LIGGGHTS), else -1

    @property
    def power_w(self) -> float:
        """Loading power taken by the body (W): share * F * approach."""
        return self.share * self.force_n * self.approach_m_per_s


@dataclass
class StressingEvent:
    """A finished stressing event of one rock body."""

    body_id: int
    work_j: float                 # the event's energy by its rule (J): loading work ("impact") or peak W ("first_drop")
    t_start_s: float
    t_peak_s: float
    t_end_s: float
    contact_point: tuple          # contact point of the largest force at the peak (m)
    peak_force_n: float
    n_samples: int
    peak_work_j: float = 0.0      # peak of the net stored work W (J)
    loading_work_j: float = 0.0   # loading work L: sum over contacts of the work while the overlap grows (J)
    n_contacts_max: int = 0
    rule: str = DEFAULT_EVENT_RULE

    def specific_energy_j_per_kg(self, mass_kg: float) -> float:
        """E = W_peak / m (J/kg), the event's E of paper Eq. 7."""
        if not mass_kg > 0:
            raise ValueError(f"mass_kg must be > 0, got {mass_kg!r}")
        return self.work_j / mass_kg


@dataclass
class _Open:
    t_start_s: float
    work_j: float = 0.0
    peak_j: float = 0.0
    t_peak_s: float = 0.0
    peak_point: tuple = (0.0, 0.0, 0.0)
    peak_force_n: float = 0.0
    last: dict = field(default_factory=dict)   # other_id -> (share * F, approach) at the previous sample
    n_samples: int = 0
    loading_j: float = 0.0
    n_contacts_max: int = 0
    v0: tuple | None = None        # the body's velocity at the event's first sample (m/s)


class EventTracker:
    """Segments each rock body's contact history into stressing events (see the module docstring).

    Call :meth:`update` once per callback sample for every rock body, with the
    body's current contacts and the time elapsed since the previous sample.
    """

    def __init__(self, end_drop: float = DEFAULT_END_DROP, rule: str = DEFAULT_EVENT_RULE,
                 end_fraction: float = DEFAULT_END_FRACTION, speed_fraction: float = DEFAULT_SPEED_FRACTION):
        if rule not in EVENT_RULES:
            raise ValueError(f"event rule must be one of {EVENT_RULES}, got {rule!r}")
        if not (0.0 < end_drop < 1.0):
            raise ValueError(f"end_drop must be in (0, 1), got {end_drop!r}")
        if not (0.0 <= end_fraction < 1.0):
            raise ValueError(f"end_fraction must be in [0, 1), got {end_fraction!r}")
        if not (0.0 <= speed_fraction < 1.0):
            raise ValueError(f"speed_fraction must be in [0, 1), got {speed_fraction!r}")
        self.rule = rule
        self.speed_fraction = float(speed_fraction)
        self.end_drop = float(end_drop)
        self.end_fraction = float(end_fraction)
        self._open: dict[int, _Open] = {}

    def open_ids(self) -> list:
        """Bodies with an open event, sorted."""
        return sorted(self._open)

    def close(self, body_id: int, now_s: float):
        """Close the open event of ``body_id`` now (end of the run); return it, or None."""
        ev = self._open.pop(body_id, None)
        return None if ev is None else self._finished(body_id, ev, now_s)

    def _finished(self, body_id: int, ev: "_Open", now_s: float):
        energy = ev.loading_j if self.rule == "impact" else ev.peak_j
        if not (energy > 0.0 and math.isfinite(energy)):
            return None
        return StressingEvent(
            body_id=body_id, work_j=energy, t_start_s=ev.t_start_s, t_peak_s=ev.t_peak_s,
            t_end_s=now_s, contact_point=ev.peak_point, peak_force_n=ev.peak_force_n,
            n_samples=ev.n_samples, peak_work_j=ev.peak_j, loading_work_j=ev.loading_j,
            n_contacts_max=ev.n_contacts_max, rule=self.rule,
        )

    def is_open(self, body_id: int) -> bool:
        return body_id in self._open

    def open_energy_j(self, body_id: int) -> float:
        """The energy (J) the open event of ``body_id`` would have if it closed now, by the rule:
        its loading work ("impact") or its peak W ("first_drop"); 0 if none is open."""
        ev = self._open.get(body_id)
        if ev is None:
            return 0.0
        return ev.loading_j if self.rule == "impact" else ev.peak_j

    def open_peak_j(self, body_id: int) -> float:
        """Peak net loading work (J) of the open event of ``body_id`` (0 if none is open)."""
        ev = self._open.get(body_id)
        return ev.peak_j if ev is not None else 0.0

    def forget(self, body_id: int) -> None:
        """Drop any open event of ``body_id`` (the body broke or left the scene)."""
        self._open.pop(body_id, None)

    def update(self, body_id: int, contacts: list, interval_s: float, now_s: float, dt_s: float | None = None,
               velocity_leads: bool = True, velocity=None):
        """Advance body ``body_id`` by one sample; return a :class:`StressingEvent` if one ended, else None.

        ``contacts``: list of :class:`ContactSample` (contacts carrying a nonzero
        normal force); ``interval_s``: time since the previous sample; ``dt_s``:
        the DEM time step (default: ``interval_s``, i.e. a sample every step).
        ``velocity_leads``: True when sampled after YADE's NewtonIntegrator (the
        velocity v(n+1/2) already moved the bodies past the force sample), False
        when sampled before it (v(n-1/2) is the velocity that brought them there).
        ``velocity``: the body's velocity (m/s), used by the "impact" rule to tell whether
        the impact is still going on (without it, the impact ends as if the body had stopped).
        """
        ev = self._open.get(body_id)
        if ev is None:
            if not contacts:
                return None
            ev = _Open(t_start_s=now_s - interval_s,
                       v0=tuple(float(x) for x in velocity) if velocity is not None else None)
            self._open[body_id] = ev
        # trapezoid rule in displacement per contact; a new contact had no force at the previous sample
        dt = interval_s if dt_s is None or not dt_s > 0 else min(float(dt_s), interval_s)
        frac = 1.0 - dt / interval_s if interval_s > 0 else 0.0    # (N - 1) / N
        dw = 0.0
        load = 0.0
        new_last = {}
        for c in contacts:
            f_now = c.share * c.force_n
            f0, a0 = ev.last.get(c.other_id, (0.0, c.approach_m_per_s))
            a1 = c.approach_m_per_s
            if velocity_leads:
                du = interval_s * (a0 + 0.5 * (a1 - a0) * frac)
            else:
                du = interval_s * (a1 - 0.5 * (a1 - a0) * frac)
            dwc = 0.5 * (f0 + f_now) * du
            dw += dwc
            if dwc > 0.0:
                load += dwc
            new_last[c.other_id] = (f_now, c.approach_m_per_s)
        for other, (f0, a0) in ev.last.items():   # contacts that ended during the interval
            if other not in new_last and velocity_leads:
                dwc = 0.5 * f0 * a0 * interval_s
                dw += dwc
                if dwc > 0.0:
                    load += dwc
        ev.last = new_last
        ev.work_j += dw
        ev.loading_j += load
        ev.n_samples += 1
        ev.n_contacts_max = max(ev.n_contacts_max, len(contacts))
        if ev.work_j > ev.peak_j:
            ev.peak_j = ev.work_j
            ev.t_peak_s = now_s
            if contacts:
                top = max(contacts, key=lambda c: c.force_n)
                ev.peak_point = tuple(float(x) for x in top.point)
                ev.peak_force_n = float(top.force_n)
        if self.rule == "impact":    # released, and no contact took load in this sample (the next one may begin)
            released = ev.peak_j > 0 and ev.work_j <= self.end_fraction * ev.peak_j and load <= 0.0
            if self._moving_in(ev, velocity):
                return None
        else:
            released = ev.peak_j > 0 and ev.work_j <= (1.0 - self.end_drop) * ev.peak_j
        if released or not contacts:
            del self._open[body_id]
            return self._finished(body_id, ev, now_s)
        return None

    def _moving_in(self, ev: "_Open", velocity) -> bool:
        """Whether the body still moves along its first-contact direction faster than speed_fraction of that speed."""
        if ev.v0 is None or velocity is None:
            return False
        v0 = ev.v0      # three floats: plain arithmetic (numpy's per-call overhead, every step for every loaded body)
        s0 = math.sqrt(v0[0] * v0[0] + v0[1] * v0[1] + v0[2] * v0[2])
        if not s0 > 0.0:
            return False
        along = float(velocity[0]) * v0[0] + float(velocity[1]) * v0[1] + float(velocity[2]) * v0[2]
        return along / s0 > self.speed_fraction * s0
