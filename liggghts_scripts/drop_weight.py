"""The drop-weight scene in LIGGGHTS: the steel ball, the rock particle, the anvil (docs/engines.md).

As the YADE scene (yade_scripts/drop_weight.py): z up, the anvil's top at z = 0; the particle of
size d (the same stream-0 draws: its shape, resting on its most stable face) ``placement_gap_fraction``
d above it; the 88 mm steel ball the same gap above the particle's highest vertex, over its
centroid, moving down at the impact velocity (``impactor = "none"``: no ball, the particle falls
on the anvil at that speed). Here the anvil is a flat steel wall (``fix wall/gran``, atom type 1
of steel: YADE's is a slab of side max(6 d, ball), which fragments can fall off), the ball a
LIGGGHTS sphere of steel, the particle and its fragments multisphere bodies with the cell's
exact mass and inertia (``bodies``; balls at most d / 2). The run ends
``post_separation_steps`` after the impactor has left its last contact moving up, or at
``max_time_s``; the summary is the YADE scene's (impact and rebound velocity, rebound ratio,
contact duration, peak normal force on the impactor, elastic part, at the records).
"""
from __future__ import annotations

import math
import time

import numpy as np

from yade_scripts import draws
from yade_scripts.shapes import cube_vertices, perturbed_sphere_hull, rest_on_stable_face

from . import runtime
from .bodies import NewBody
from .breakage import LiggghtsBreakage
from .contact_model import STEEL_TYPE
from .contacts import Atoms
from .mpi import world
from .outputs import EnergyRecorder, VtkSeries, write_fragments_csv
from .scene import Scene, write_data_file


def particle_vertices(params: dict, rng) -> np.ndarray:
    """The particle's vertices (centred, resting orientation), drawn as the YADE scene draws them."""
    d = params["particle_size_m"]
    if params["particle_shape"] == "cube":
        return cube_vertices(d)
    v = perturbed_sphere_hull(rng, d, params["shape"]["n_vertices"], params["shape"]["roughness"])
    return rest_on_stable_face(v)


class DropWeight:
    """The run (module doc)."""

    def __init__(self, params: dict):
        self.params = params
        d = params["particle_size_m"]
        gap = params["placement_gap_fraction"] * d
        rng = draws.run_generator(params, draws.SHAPE_STREAM)
        v = particle_vertices(params, rng)
        v = v - np.array([0.0, 0.0, v[:, 2].min() - gap])
        self.ball = params["impactor"] == "ball"
        r_ball = 0.5 * params["ball_diameter_m"]
        v_imp = float(params["impact_velocity_m_per_s"])
        spheres, top = [], float(v[:, 2].max())
        if self.ball:
            c = v.mean(axis=0)
            spheres.append((STEEL_TYPE, r_ball, params["impactor_material"]["density_kg_per_m3"], float(c[0]),
                            float(c[1]), top + gap + r_ball))
        half = 3.0 * max(6.0 * d, 2.0 * r_ball)
        box = (np.array([-half, -half, -0.5 * d]), np.array([half, half, top + 4.0 * r_ball + 20.0 * d]))
        if spheres:
            write_data_file("drop.data", spheres, box)
        self.scene = sc = Scene(params, "drop.data" if spheres else None, box, [((0.0, 0.0, 1.0), 0.0)], ball_cap_m=0.5 * d,
                                skin_m=0.05 * d, id_offset=10, ground="steel")
        self.ball_tag = 1 if self.ball else None
        if self.ball:
            sc.lmp.command(f"velocity spheres set 0.0 0.0 {-v_imp!r} units box")
        sc.atoms = Atoms.read(sc.lmp)
        sc.set_timestep(v_imp, extra_sizes_m=[d])
        mass = params["material"]["density_kg_per_m3"] * math.pi / 6.0 * d ** 3
        vel = (0.0, 0.0, 0.0) if self.ball else (0.0, 0.0, -v_imp)
        self.rock_id = sc.bodies.insert([NewBody(v, mass, vel, (0.0, 0.0, 0.0), volume_m3=math.pi / 6.0 * d ** 3)],
                                        lithology=params["lithology"])[0]
        sc.read()
        self.dt_terms = sc.set_timestep(v_imp)
        sc.after_replacement = lambda: sc.set_timestep(v_imp)
        if params["breakage"]["enabled"]:
            sc.breakage = LiggghtsBreakage(params, sc.registry, sc.bodies,
                                           draws.run_generator(params, draws.BREAKAGE_STREAM),
                                           energies=sc.scene_energies, planes=sc.planes, refresh=sc.read)
        self.rank0 = sc.lmp.rank == 0
        self.recorder = EnergyRecorder()
        self.vtk = VtkSeries(write_files=self.rank0)
        self.v_imp = v_imp
        self.t_contact0 = self.t_sep = self.step_sep = None
        self.peak_force_n = 0.0
        self.summary = {"impact_velocity_m_per_s": v_imp, "rebound_velocity_m_per_s": None, "rebound_ratio": None,
                        "contact_duration_s": None, "peak_force_n": 0.0, "end_reason": None}

    def _impactor(self) -> tuple[float, float, float, float]:
        """(vz, kinetic energy, potential energy, |sum of the normal forces on it|) of the impactor."""
        sc = self.scene
        cs = sc.contacts
        if self.ball:
            rows = sc.atoms.gather(sc.atoms.tag == self.ball_tag, "v", "mass", "x", "omega", "r")
            vz = float(rows[0, 3]) if len(rows) else 0.0
            m = float(rows[0, 4]) if len(rows) else 0.0
            ke = 0.5 * m * float((rows[0, 1:4] ** 2).sum()) + 0.2 * m * float(rows[0, 11] ** 2 * (rows[0, 8:11] ** 2).sum()) \
                if len(rows) else 0.0
            pe = m * sc.g * float(rows[0, 7]) if len(rows) else 0.0
            f = float(cs.force_n[cs.tj == self.ball_tag].sum())
            return vz, ke, pe, f
        st = sc.state
        r = st.row(self.rock_id) if self.rock_id in sc.registry else None
        vz = float(st["v"][r][2]) if r is not None else 0.0
        return vz, 0.0, 0.0, float(cs.force_n.sum())

    def record(self) -> dict:
        sc = self.scene
        ke_r, pe_r, vmax = sc.rock_energy()
        _, ke_i, pe_i, _ = self._impactor()
        return self.recorder.record(step=sc.step, time_s=sc.time_s, ke_rock_j=ke_r, ke_impactor_j=ke_i, ke_bed_j=0.0,
                                    pe_rock_j=pe_r, pe_impactor_j=pe_i, pe_bed_j=0.0,
                                    elastic_rock_contacts_j=sc.finder.elastic_energy_j(sc.contacts),
                                    n_rock=len(sc.registry), v_rock_max_m_per_s=vmax)

    def check(self) -> str | None:
        sc = self.scene
        runtime.check_state(sc.state, sc.registry, self.params, sc.step)
        vz, _, _, f = self._impactor()
        self.peak_force_n = max(self.peak_force_n, f)
        self.summary["peak_force_n"] = self.peak_force_n
        touching = f > 0.0
        if touching and self.t_contact0 is None:
            self.t_contact0 = sc.time_s
        if self.t_contact0 is not None and self.t_sep is None and not touching and vz > 0.0:
            self.t_sep, self.step_sep = sc.time_s, sc.step
            self.summary.update(rebound_velocity_m_per_s=vz, rebound_ratio=vz / self.v_imp,
                                contact_duration_s=self.t_sep - self.t_contact0)
        if self.t_sep is not None and sc.step - self.step_sep >= self.params["post_separation_steps"]:
            return "separated"
        if sc.time_s >= self.params["max_time_s"]:
            return "max_time"
        return None

    def write_frame(self):
        sc = self.scene
        self.vtk.write(sc.time_s, sc.vtk_rocks(), sc.vtk_spheres(sc.atoms.single()))

    def run(self) -> dict:
        sc, params = self.scene, self.params
        period = int(params["output"]["record_period_steps"])
        vtk_dt = params["output"]["vtk_period_s"]
        progress = runtime.Progress(t_end_s=params["max_time_s"])
        self.record()
        self.write_frame()
        t0, c0, s0 = time.time(), time.process_time(), sc.step
        reason = None
        while reason is None:
            sc.advance(period - sc.step % period)
            if sc.step % period:
                continue
            row = self.record()
            if self.vtk.due(sc.time_s, vtk_dt):
                self.write_frame()
            progress(sc.step, sc.time_s, f"ke_rock_j={row['ke_rock_j']:.4g} n_rock={len(sc.registry)}")
            reason = self.check()
        self.summary["end_reason"] = reason
        return {"loop_wall_s": time.time() - t0, "loop_cpu_s": time.process_time() - c0, "loop_steps": sc.step - s0,
                "n_bodies": int(sc.lmp.natoms())}

    def finish(self, t_wall0: float, loop: dict) -> None:
        sc = self.scene
        if sc.breakage is not None:
            sc.breakage.finish(sc.time_s, sc.step, sc.state, sc.atoms)
            sc.read()
        self.write_frame()
        if self.rank0:
            write_fragments_csv("fragments.csv", sc.registry, sc.state)
            self.recorder.write("energy.csv")
        runtime.write_completion(self.params, t_wall0, sc.step, sc.time_s, sc.dt_s,
                                 {"summary": self.summary, "timestep": self.dt_terms, "loop": loop,
                                  "end_reason": self.summary["end_reason"], "cut": False,
                                  "liggghts": {"commands": sc.lmp.n_commands, "input_record": "in.liggghts"}})


def main():
    t_wall0 = time.time()
    params = runtime.load_params("params.json")
    dw = DropWeight(params)
    loop = dw.run()
    dw.finish(t_wall0, loop)
    runtime.Progress()(dw.scene.step, dw.scene.time_s, "done", force=True)
    world().finalize()
