"""A rock body inserted in LIGGGHTS has its cell's exact mass, centroid and inertia (LIGGGHTS' own
record of it, compute multisphere), its balls lie inside the cell, and the state the scenes read
back from the balls is LIGGGHTS' own (real LIGGGHTS under Debian's python3.11)."""
from __future__ import annotations

import json
import subprocess
import textwrap

from workflows.core.paths import REPO_ROOT
from workflows.run import liggghts_engine

SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {repo!r})
    import numpy as np
    from breakage_plugin import load_material
    from liggghts_scripts.bodies import NewBody, RockBodies
    from liggghts_scripts.contact_model import ContactMap
    from liggghts_scripts.engine import Liggghts
    from liggghts_scripts.scene import HEADER
    from yade_scripts.breakage.clump_geometry import mass_properties
    from yade_scripts.registry import RockRegistry
    from yade_scripts.shapes import perturbed_sphere_hull, random_rotation
    from scipy.spatial import ConvexHull
    params = {{"material": load_material("limestone").to_dict()}}
    lmp = Liggghts()
    cm = ContactMap(params)
    lmp.commands(HEADER + "\\nregion box block -2 2 -2 2 -1 3 units box\\ncreate_box 3 box\\nneighbor 0.01 bin")
    lmp.commands(cm.commands())
    lmp.command(cm.wall_command("w0", "zplane", -1.0))
    lmp.command("fix ms all multisphere allow_group_and_set yes")
    lmp.command("timestep 1e-6")
    rng = np.random.default_rng(7)
    v = perturbed_sphere_hull(rng, 0.5, 40, 0.3) @ random_rotation(rng).T + np.array([0.3, -0.2, 1.0])
    reg = RockRegistry()
    rb = RockBodies(lmp, params, reg, ball_cap_m=0.05)
    mass = 2710.0 * np.pi / 6 * 0.5 ** 3
    (bid,) = rb.insert([NewBody(v, mass, (1.0, 0.0, -2.0), (0.0, 3.0, 0.0))], lithology="limestone")
    st = rb.state()
    r = st.row(bid)
    # LIGGGHTS' own record of the body (fix multisphere's data, through compute multisphere)
    own = {{}}
    for prop, n in (("masstotal", 1), ("inertia", 3), ("xcm", 3), ("vcm", 3), ("omega", 3)):
        lmp.command(f"compute c_{{prop}} all multisphere property {{prop}}")
        own[prop] = lmp.compute_local(f"c_{{prop}}", n, 1)
        own[prop] = float(own[prop][0]) if n == 1 else own[prop][0].tolist()
    V, c, G = mass_properties(v)
    inertia = (np.trace(G) * np.eye(3) - G) * mass / V
    world = rb.world_vertices(bid, st)
    hull = ConvexHull(world)
    from liggghts_scripts.contacts import Atoms
    a = Atoms.read(lmp)
    balls = a.body >= 0
    out = (a.x[balls] @ hull.equations[:, :3].T + hull.equations[:, 3]).max(axis=1) + a.r[balls]
    print(json.dumps({{"mass": own["masstotal"], "mass_want": mass,
                       "moments": sorted(own["inertia"]),
                       "moments_want": sorted(float(x) for x in np.linalg.eigvalsh(inertia)),
                       "xcm": own["xcm"], "xcm_want": (c + np.array([1.0, 0.0, -2.0]) * 1e-6).tolist(),
                       "xcm_read": st["x"][r].tolist(), "v_read": st["v"][r].tolist(), "w_read": st["w"][r].tolist(),
                       "v": own["vcm"], "w": own["omega"], "n_balls": int(balls.sum()),
                       "ball_outside_m": float(out.max())}}))
""")


def test_inserted_body_has_the_cells_mass_centroid_and_inertia(tmp_path):
    (tmp_path / "t.py").write_text(SCRIPT.format(repo=str(REPO_ROOT)))
    res = subprocess.run([liggghts_engine.PYTHON, "t.py"], cwd=tmp_path, env=liggghts_engine.env(1),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:] + (tmp_path / "liggghts.screen").read_text()[-2000:]
    d = json.loads(res.stdout.strip().splitlines()[-1])
    assert abs(d["mass"] - d["mass_want"]) <= 1e-12 * d["mass_want"]
    for got, want in zip(d["moments"], d["moments_want"]):
        assert abs(got - want) <= 1e-9 * want
    for got, want in zip(d["xcm"], d["xcm_want"]):
        assert abs(got - want) <= 1e-9
    assert abs(d["v"][0] - 1.0) < 1e-9 and abs(d["w"][1] - 3.0) < 1e-9
    # the state read back from the balls (bodies.RockBodies.state) is LIGGGHTS' own
    for k in ("xcm", "v", "w"):
        got = d[k + "_read" if k == "xcm" else k + "_read"]
        assert max(abs(a - b) for a, b in zip(got, d[k])) < 1e-9, (k, got, d[k])
    assert d["n_balls"] >= 10
    assert d["ball_outside_m"] <= 1e-9      # every ball inside the cell (the layout's tangent balls)
