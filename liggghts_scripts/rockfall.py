"""The rockfall scene in LIGGGHTS: the same bed, block and run end as the YADE scene (docs/engines.md).

The settled bed of the run directory (``bed.npz``, written by the host from the bed cache: the
spheres YADE settled, imported as they are, not settled again) becomes LIGGGHTS atoms of type 1
with the lithology's density; the bed keeps its bottom wall and, with far field "omitted", its
four lateral walls at the bed's extent (far field "fixed": the spheres outside the free zone are
frozen, no lateral walls). The block is the YADE scene's (the same stream-0 draws: shape,
orientation; its lowest vertex ``placement_gap_fraction`` bed diameters above the highest bed
sphere within 0.6 D of the axis), moving down at sqrt(2 g h), as a multisphere body with the
cell's exact mass and inertia (``bodies``). The time step follows yade_scripts/timestep.py's rule;
with overlap speed "current" it is set again at every record. The run ends by ``run_end``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from yade_scripts import draws
from yade_scripts.shapes import perturbed_sphere_hull, random_rotation

from . import runtime
from .bodies import NewBody
from .breakage import LiggghtsBreakage
from .contact_model import BED_TYPE
from .contacts import Atoms
from .mpi import world
from .outputs import EnergyRecorder, VtkSeries, write_fragments_csv
from .run_end import EndCheck
from .scene import Scene, write_data_file


def top_below(xyzr: np.ndarray, x: float, y: float, radius_m: float) -> float:
    """Highest sphere top (m) within ``radius_m`` of (x, y) (whole bed if none): the YADE scene's rule."""
    sel = np.hypot(xyzr[:, 0] - x, xyzr[:, 1] - y) < radius_m
    z = xyzr[sel] if sel.any() else xyzr
    return float((z[:, 2] + z[:, 3]).max())


def block_vertices(params: dict, rng, xyzr: np.ndarray) -> np.ndarray:
    """The block's world vertices, drawn as the YADE scene draws them (yade_scripts/rockfall.py)."""
    D = params["block_size_m"]
    v = perturbed_sphere_hull(rng, D, params["shape"]["n_vertices"], params["shape"]["roughness"])
    v = v @ random_rotation(rng).T
    top = top_below(xyzr, 0.0, 0.0, 0.6 * D)
    gap = params["placement_gap_fraction"] * params["bed"]["d_m"]
    return v + np.array([0.0, 0.0, top + gap - v[:, 2].min()])


def build(params: dict, xyzr: np.ndarray) -> Scene:
    """The LIGGGHTS scene: bed atoms, walls, material law (no block yet)."""
    bed, D = params["bed"], params["block_size_m"]
    lig = params.get("liggghts") or {}
    half = bed["extent_m"] / 2.0
    top = float((xyzr[:, 2] + xyzr[:, 3]).max())
    e = params["material"]["restitution"]
    room = max(2.0 * e * e * params.get("height_m", D), 2.0 * D) + 2.0 * D
    margin = 5.0 * D
    box = (np.array([-half - margin, -half - margin, -0.5 * bed["d_m"]]), np.array([half + margin, half + margin, top + room]))
    rho = params["material"]["density_kg_per_m3"]
    write_data_file("bed.data", [(BED_TYPE, r, rho, x, y, z) for x, y, z, r in xyzr], box)
    planes = [((0.0, 0.0, 1.0), 0.0)]
    if bed["far_field"] == "omitted":
        planes += [((1.0, 0.0, 0.0), -half), ((-1.0, 0.0, 0.0), -half), ((0.0, 1.0, 0.0), -half), ((0.0, -1.0, 0.0), -half)]
    frozen = ()
    if bed["far_field"] == "fixed":
        fz = bed["free_zone_m"] / 2.0
        frozen = [k + 1 for k, (x, y, _, _) in enumerate(xyzr) if abs(x) > fz or abs(y) > fz]
    cap = float(lig.get("ball_radius_factor", 1.0)) * bed["d_m"]
    skin = float(lig.get("skin_fraction", 0.1)) * bed["d_m"]
    return Scene(params, "bed.data", box, planes, ball_cap_m=cap, skin_m=skin, frozen_tags=frozen,
                 id_offset=len(xyzr) + 10, max_balls_fragment=int(lig.get("max_balls_fragment", 40)))


def _impact_speed(params: dict) -> float:
    return float(params["impact_velocity_m_per_s"])


class Rockfall:
    """The run: the scene, the block, the breakage model, the records (module doc)."""

    def __init__(self, params: dict):
        self.params = params
        self.xyzr = np.load(params["bed"]["file"])["xyzr"]
        self.scene = sc = build(params, self.xyzr)
        self.top = float((self.xyzr[:, 2] + self.xyzr[:, 3]).max())
        rng = draws.run_generator(params, draws.SHAPE_STREAM)
        verts = block_vertices(params, rng, self.xyzr)
        D, rho = params["block_size_m"], params["material"]["density_kg_per_m3"]
        sc.atoms = Atoms.read(sc.lmp)
        sc.set_timestep(_impact_speed(params), extra_sizes_m=[D])
        mass = rho * math.pi / 6.0 * D ** 3
        self.rock_id = sc.bodies.insert([NewBody(verts, mass, (0.0, 0.0, -_impact_speed(params)), (0.0, 0.0, 0.0),
                                                 volume_m3=math.pi / 6.0 * D ** 3)], lithology=params["lithology"])[0]
        sc.read()
        self.dt_terms = sc.set_timestep(_impact_speed(params))
        sc.after_replacement = self._after_replacement
        if params["breakage"]["enabled"]:
            sc.breakage = LiggghtsBreakage(params, sc.registry, sc.bodies,
                                           draws.run_generator(params, draws.BREAKAGE_STREAM),
                                           energies=sc.scene_energies, planes=sc.planes, refresh=sc.read)
        self.end = EndCheck(params, sc.breakage, self.top)
        self.recorder = EnergyRecorder()
        self.rank0 = sc.lmp.rank == 0
        self.vtk = VtkSeries(write_files=self.rank0)
        self.z0 = float(sc.state["x"][sc.state.row(self.rock_id)][2])
        self.ke0 = sc.rock_energy()[0]
        self.half = params["bed"]["extent_m"] / 2.0
        self.summary = {"ke_rock_initial_j": self.ke0, "ke_rock_final_j": None, "block_descent_m": 0.0,
                        "first_contact_time_s": None, "first_contact_xyz_m": None, "end_reason": None, "end_criterion": self.end.criterion,
                        "end_time_s": None}

    def _after_replacement(self):
        self.scene.set_timestep(self._overlap_speed())

    def _overlap_speed(self) -> float:
        v = _impact_speed(self.params)
        if self.params["fidelity"].get("overlap_speed", "impact") == "current":   # the fastest body now
            sc = self.scene
            a = sc.atoms
            own = a.owned() & a.single()
            fast = float(np.sqrt((a.v[own] ** 2).sum(axis=1)).max()) if own.any() else 0.0
            if len(sc.registry):
                fast = max(fast, float(np.sqrt((sc.state["v"] ** 2).sum(axis=1)).max()))
            v = min(v, float(sc.comm.allreduce([fast], "max")[0]))
        return v

    def record(self) -> dict:
        sc = self.scene
        single = sc.atoms.single()
        ke_b, pe_b = sc.sphere_energy(single)
        ke_r, pe_r, vmax = sc.rock_energy()
        return self.recorder.record(step=sc.step, time_s=sc.time_s, ke_rock_j=ke_r, ke_impactor_j=0.0, ke_bed_j=ke_b,
                                    pe_rock_j=pe_r, pe_impactor_j=0.0, pe_bed_j=pe_b,
                                    elastic_rock_contacts_j=sc.finder.elastic_energy_j(sc.contacts),
                                    n_rock=len(sc.registry), v_rock_max_m_per_s=vmax)

    def write_frame(self):
        sc = self.scene
        self.vtk.write(sc.time_s, sc.vtk_rocks(), sc.vtk_spheres(sc.atoms.single()))

    def _guards(self) -> list:
        """Each body's (id, info, state, ke, touching, outside); YADE's guards raise for the old criteria."""
        sc = self.scene
        st = sc.state
        touching = set(int(b) for b in sc.contacts.body)
        out = []
        for bid in sc.registry.ids():
            p = st["x"][st.row(bid)]
            if p[2] < 0.0:
                raise runtime.SceneFailure(f"guard bed_bottom: rock body {bid} went below the bed bottom (z = {p[2]:.4g} m)")
            outside = abs(p[0]) > self.half or abs(p[1]) > self.half
            if outside and self.end.criterion in ("max_time", "impact_over"):
                raise runtime.SceneFailure(f"guard bed_extent: rock body {bid} left the bed's extent at "
                                           f"({p[0]:.3g}, {p[1]:.3g})")
            out.append((bid, sc.registry[bid], st, sc.bodies.kinetic_energy_j(bid, st), bid in touching, outside))
        return out

    def check(self) -> str | None:
        sc = self.scene
        runtime.check_state(sc.state, sc.registry, self.params, sc.step)
        bodies = self._guards()
        ke = sum(b[3] for b in bodies)
        self.summary["ke_rock_final_j"] = ke
        self.summary["first_contact_time_s"] = sc.first_contact_time_s
        self.summary["first_contact_xyz_m"] = sc.first_contact_xyz_m
        if self.rock_id in sc.registry:
            self.summary["block_descent_m"] = self.z0 - float(sc.state["x"][sc.state.row(self.rock_id)][2])
        else:
            self.summary["block_descent_m"] = None
        reason = self.end.update(sc.time_s, sc.touched, ke / max(self.ke0, 1e-300), bodies)
        if reason == "impact_over":
            self.summary["impact_over_counts"] = dict(self.end.last)
        elif reason == "rest" and self.end.last:
            self.summary["end_counts"] = dict(self.end.last)
        return reason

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
            if params["fidelity"].get("overlap_speed", "impact") == "current":
                sc.set_timestep(self._overlap_speed())
            if self.vtk.due(sc.time_s, vtk_dt):
                self.write_frame()
            progress(sc.step, sc.time_s, f"ke_rock_j={row['ke_rock_j']:.4g} n_rock={len(sc.registry)}")
            reason = self.check()
        self.summary["end_reason"] = reason
        self.summary["end_time_s"] = sc.time_s
        return {"loop_wall_s": time.time() - t0, "loop_cpu_s": time.process_time() - c0, "loop_steps": sc.step - s0,
                "n_bodies": int(sc.lmp.natoms()), "n_bed_spheres": int(len(self.xyzr))}

    def finish(self, t_wall0: float, loop: dict) -> None:
        sc = self.scene
        if sc.breakage is not None:
            sc.breakage.finish(sc.time_s, sc.step, sc.state, sc.atoms)
            sc.read()      # a breakage made at the end inserted its fragments
        self.write_frame()
        if self.rank0:
            write_fragments_csv("fragments.csv", sc.registry, sc.state, origin_xy=sc.first_contact_xyz_m,
                                rest_speed_m_per_s=(self.params.get("end") or {}).get("rest_speed_m_per_s"),
                                touching=(int(b) for b in (sc.contacts.body if sc.contacts is not None else ())),
                                half_extent_m=self.half, rested=self.end.rested)
            self.recorder.write("energy.csv")
        reason = self.summary["end_reason"]
        cut = self.end.cut(reason)
        self.summary["cut"] = cut
        runtime.write_completion(self.params, t_wall0, sc.step, sc.time_s, sc.dt_s,
                                 {"summary": self.summary, "timestep": self.dt_terms, "loop": loop,
                                  "end_reason": reason, "cut": cut,
                                  "liggghts": {"commands": sc.lmp.n_commands, "input_record": "in.liggghts"}})


def main():
    t_wall0 = time.time()
    params = runtime.load_params("params.json")
    rf = Rockfall(params)
    loop = rf.run()
    rf.finish(t_wall0, loop)
    runtime.Progress()(rf.scene.step, rf.scene.time_s, "done", force=True)
    world().finalize()
