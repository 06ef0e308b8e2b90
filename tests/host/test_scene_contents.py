"""What each generated scene.py holds, and that nothing in it is unused.

For every scene kind and variant the generated script is parsed with ``ast`` and
checked against an independent model of the scene:

* bodies: the builders the script calls (``drop_weight.add_anvil`` ...) are exactly
  the ones the scene needs; what each builder creates (shape, material class, fixed
  or not) is a table below that is itself checked against the source of
  ``yade_scripts/`` (the shape and material constructors each builder reaches);
* functors: from the bodies present, the pairs of bodies that can touch are listed;
  YADE's dispatch (most specialised functor along the class hierarchy, measured with
  ``__mro__`` in YADE 2023.02a) picks the Ig2 / Ip2 / Law2 of each pair, and the Bo1
  of each shape. The script must hold exactly those: none missing (a missing Ip2
  aborts YADE with "Undefined or ambiguous IPhys dispatch"), none unused;
* engines: exactly ForceResetter, the collider, the interaction loop, the rock
  contact PyRunner and NewtonIntegrator (no local damping), plus the breakage
  PyRunner only with breakage on; every PyRunner command names a global of main();
* recorders and names: every object main() creates is used, every import is used,
  every output writer writes its file.
"""
from __future__ import annotations

import ast
import itertools
from pathlib import Path

import pytest

from workflows.scene.specs import DropWeightSpec, RockfallSpec
from workflows.scene.scriptgen import scene_script

REPO = Path(__file__).resolve().parents[2]
YS = REPO / "yade_scripts"

# --------------------------------------------------------------------------- YADE class hierarchy
#: __mro__ of the classes involved, as printed by YADE 2023.02a on this machine
#: (``[k.__name__ for k in ViscElMat.__mro__]`` etc.), up to the functor base classes.
MRO = {
    "FrictMat": ["FrictMat", "ElastMat", "Material"],
    "ViscElMat": ["ViscElMat", "FrictMat", "ElastMat", "Material"],
    "PolyhedraMat": ["PolyhedraMat", "FrictMat", "ElastMat", "Material"],
    "Sphere": ["Sphere", "Shape"], "Polyhedra": ["Polyhedra", "Shape"], "Wall": ["Wall", "Shape"],
    "ScGeom": ["ScGeom", "GenericSpheresContact", "IGeom"], "PolyhedraGeom": ["PolyhedraGeom", "IGeom"],
    "FrictPhys": ["FrictPhys", "NormShearPhys", "NormPhys", "IPhys"],
    "ViscElPhys": ["ViscElPhys", "FrictPhys", "NormShearPhys", "NormPhys", "IPhys"],
    "PolyhedraPhys": ["PolyhedraPhys", "FrictPhys", "NormShearPhys", "NormPhys", "IPhys"],
}
#: functors of YADE that could serve these scenes (the candidates dispatch chooses from)
CANDIDATE_FUNCTORS = [
    "Bo1_Sphere_Aabb", "Bo1_Polyhedra_Aabb", "Bo1_Wall_Aabb",
    "Ig2_Sphere_Sphere_ScGeom", "Ig2_Wall_Sphere_ScGeom", "Ig2_Sphere_Polyhedra_ScGeom",
    "Ig2_Polyhedra_Polyhedra_PolyhedraGeom", "Ig2_Wall_Polyhedra_PolyhedraGeom",
    "Ip2_ViscElMat_ViscElMat_ViscElPhys", "Ip2_FrictMat_FrictMat_FrictPhys", "Ip2_FrictMat_PolyhedraMat_FrictPhys",
    "Ip2_PolyhedraMat_PolyhedraMat_PolyhedraPhys",
    "Law2_ScGeom_ViscElPhys_Basic", "Law2_ScGeom_FrictPhys_CundallStrack",
    "Law2_PolyhedraGeom_PolyhedraPhys_Volumetric",
]


def _dispatch(prefix: str, a: str, b: str, symmetric: bool = True):
    """The functor YADE's dispatcher picks for classes (a, b): the most specialised match."""
    best, best_d = None, None
    for f in CANDIDATE_FUNCTORS:
        if not f.startswith(prefix + "_"):
            continue
        t = f.split("_")
        fa, fb = t[1], t[2]
        for x, y in ((a, b), (b, a)) if symmetric else ((a, b),):
            if fa in MRO[x] and fb in MRO[y]:
                d = MRO[x].index(fa) + MRO[y].index(fb)
                if best_d is None or d < best_d:
                    best, best_d = f, d
    return best


def _out_class(functor: str) -> str:
    return functor.split("_")[3]


# --------------------------------------------------------------------------- bodies
#: builder (module.function called in scene.py, or the breakage replacement) ->
#: body kinds it creates: (name, shape, material class, fixed)
BUILDERS = {
    "drop_weight.add_anvil": [("anvil", "Polyhedra", "PolyhedraMat", True)],
    "drop_weight.add_particle": [("rock", "Polyhedra", "PolyhedraMat", False)],
    "drop_weight.add_ball": [("ball", "Sphere", "FrictMat", False)],
    "bed.add_bed": [("bed_wall", "Wall", "ViscElMat", True), ("bed_sphere", "Sphere", "ViscElMat", False),
                    ("bed_sphere_fixed", "Sphere", "ViscElMat", True)],
    "rockfall.add_block": [("rock", "Polyhedra", "PolyhedraMat", False)],
    "ground.add_apron": [("apron", "Polyhedra", "PolyhedraMat", True)],
}
FRAGMENTS = {"polyhedron": ("fragment", "Polyhedra", "PolyhedraMat", False),
             "sphere": ("fragment", "Sphere", "FrictMat", False),
             "clump": ("fragment", "Sphere", "FrictMat", False)}     # a clump's contacts are its member spheres
#: pairs a scene deliberately gives no functor, with the guard that stops the run instead
EXCLUDED_PAIRS = {
    "rockfall": {frozenset({"rock", "bed_wall"}), frozenset({"fragment", "bed_wall"}),   # guard bed_bottom; masks
                 frozenset({"bed_sphere", "apron"})},   # collision masks (yade_scripts/ground.py): the bed never meets the apron
}
SHAPE_CTORS = {"sphere": "Sphere", "wall": "Wall", "polyhedra": "Polyhedra"}


def _parse_yade_scripts():
    """{dotted module name below yade_scripts: (functions, imported name -> (module, name or None))}."""
    mods = {}
    for p in YS.rglob("*.py"):
        parts = p.relative_to(YS).with_suffix("").parts
        package = parts[:-1]
        tree = ast.parse(p.read_text())
        funcs = {n.name: n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
        imports = {}
        for n in ast.walk(tree):   # module-level and function-local relative imports
            if isinstance(n, ast.ImportFrom) and n.level >= 1:
                base = package[:len(package) - (n.level - 1)]
                for a in n.names:
                    if n.module:
                        imports[a.asname or a.name] = (".".join(base + tuple(n.module.split("."))), a.name)
                    else:
                        imports[a.asname or a.name] = (".".join(base + (a.name,)), None)
        mods[".".join(parts)] = (funcs, imports)
    return mods


def _reached(mods, module: str, func: str, seen=None) -> tuple[set, set]:
    """(shapes, material classes) constructed by ``module.func`` and the yade_scripts functions it calls."""
    seen = seen if seen is not None else set()
    if (module, func) in seen or module not in mods or func not in mods[module][0]:
        return set(), set()
    seen.add((module, func))
    funcs, imports = mods[module]
    shapes, mats = set(), set()
    for n in ast.walk(funcs[func]):
        if not isinstance(n, ast.Call):
            continue
        f = n.func
        name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
        owner = f.value.id if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) else None
        if owner in ("utils", "polyhedra_utils") or (isinstance(f, ast.Attribute) and isinstance(f.value, ast.Attribute)
                                                     and f.value.attr == "utils"):
            if name in SHAPE_CTORS:
                shapes.add(SHAPE_CTORS[name])
            continue
        if name and name.endswith("Mat") and name in MRO:
            mats.add(name)
            continue
        if isinstance(f, ast.Name):
            target = imports.get(name, (module, name))
            s, m = _reached(mods, target[0], target[1] or name, seen)
        elif owner in imports and imports[owner][1] is None:        # from . import clip; clip.f()
            s, m = _reached(mods, imports[owner][0], name, seen)
        else:
            continue
        shapes |= s
        mats |= m
    return shapes, mats


def test_builder_table_matches_the_yade_scripts_source():
    mods = _parse_yade_scripts()
    for builder, kinds in BUILDERS.items():
        module, func = builder.split(".")
        shapes, mats = _reached(mods, module, func)
        assert shapes == {k[1] for k in kinds}, (builder, shapes)
        assert mats == {k[2] for k in kinds}, (builder, mats)
    shapes, mats = _reached(mods, "breakage.replace", "replace_body")
    assert shapes == {k[1] for k in FRAGMENTS.values()} and mats == {k[2] for k in FRAGMENTS.values()}


# --------------------------------------------------------------------------- the scenes
CASES = {
    "drop_weight_ball": DropWeightSpec("limestone", 0.02, 2.5, 1),
    "drop_weight_particle_only": DropWeightSpec("limestone", 0.02, 2.0, 1, impactor="none", particle_shape="cube"),
    "drop_weight_breakage": DropWeightSpec("limestone", 0.02, 2.5, 1, breakage_enabled=True),
    "drop_weight_breakage_spheres": DropWeightSpec("limestone", 0.02, 2.5, 1, breakage_enabled=True,
                                                   fragment_representation="sphere"),
    "rockfall": RockfallSpec("limestone", 1.0, 10.0, 1),
    "rockfall_fixed_far_field": RockfallSpec("limestone", 1.0, 10.0, 1, bed_extent_factor=4.0,
                                             bed_far_field="fixed"),
    "rockfall_breakage": RockfallSpec("limestone", 1.0, 10.0, 1, breakage_enabled=True),
    "rockfall_breakage_spheres": RockfallSpec("limestone", 1.0, 10.0, 1, breakage_enabled=True,
                                              fragment_representation="sphere"),
    "rockfall_breakage_polyhedra": RockfallSpec("limestone", 1.0, 10.0, 1, breakage_enabled=True,
                                                fragment_representation="polyhedron"),
    "rockfall_breakage_polyhedron_above": RockfallSpec("limestone", 1.0, 10.0, 1, breakage_enabled=True,
                                                       fragment_representation="polyhedron_above",
                                                       small_fragment_representation="clump"),
}
#: known defects of the generator (workflows/scene/scriptgen.py, not this test's to fix): strict
#: xfail, so the test turns red once the generator is fixed and this entry must go.
KNOWN_MISSING: dict = {}


def expected_bodies(params: dict) -> list[tuple]:
    """Body kinds of a scene, from what it must contain (docs/scenes.md)."""
    kinds = []
    if params["scene"] == "drop-weight":
        builders = ["drop_weight.add_anvil", "drop_weight.add_particle"]
        if params["impactor"] == "ball":
            builders.append("drop_weight.add_ball")
    else:
        builders = ["bed.add_bed", "rockfall.add_block", "ground.add_apron"]
    for b in builders:
        for k in BUILDERS[b]:
            if k[0] == "bed_sphere_fixed" and params["bed"]["far_field"] != "fixed":
                continue
            kinds.append(k)
    if params["breakage"]["enabled"]:
        rep = params["breakage"]["representation"]
        for r in (("polyhedron", params["breakage"]["small_representation"]) if rep == "polyhedron_above" else (rep,)):
            if FRAGMENTS[r] not in kinds:
                kinds.append(FRAGMENTS[r])
    return builders, kinds


def needed_functors(params: dict) -> dict:
    """Bo1 / Ig2 / Ip2 / Law2 the bodies of the scene need (YADE's dispatch rules)."""
    _, kinds = expected_bodies(params)
    excluded = EXCLUDED_PAIRS.get(params["scene"], set())
    many = {"bed_sphere", "bed_sphere_fixed", "bed_wall", "fragment"}   # kinds with several bodies
    need = {"bound": set(), "ig2": set(), "ip2": set(), "law2": set(), "missing": []}
    for k in kinds:
        need["bound"].add(f"Bo1_{k[1]}_Aabb")
    pairs = list(itertools.combinations(kinds, 2)) + [(k, k) for k in kinds if k[0] in many]
    for a, b in pairs:
        if a[3] and b[3]:               # two fixed bodies never interact
            continue
        if frozenset({a[0], b[0]}) in excluded:
            continue
        ig2 = _dispatch("Ig2", a[1], b[1])
        ip2 = _dispatch("Ip2", a[2], b[2])
        if ig2 is None or ip2 is None:
            need["missing"].append((a[0], b[0], "Ig2" if ig2 is None else "Ip2"))
            continue
        law2 = _dispatch("Law2", _out_class(ig2), _out_class(ip2), symmetric=False)
        need["ig2"].add(ig2)
        need["ip2"].add(ip2)
        need["law2"].add(law2)
    return need


class Script:
    """What a generated scene.py holds, read with ast."""

    def __init__(self, text: str):
        self.text = text
        self.tree = ast.parse(text)
        self.main = next(n for n in self.tree.body if isinstance(n, ast.FunctionDef) and n.name == "main")
        self.wrapper = {a.asname or a.name for n in self.tree.body if isinstance(n, ast.ImportFrom)
                        and n.module == "yade.wrapper" for a in n.names}
        self.modules = {a.asname or a.name for n in self.tree.body if isinstance(n, ast.ImportFrom)
                        and n.module == "yade_scripts" for a in n.names}
        self.other_imports = {a.asname or a.name for n in self.tree.body if isinstance(n, (ast.Import, ast.ImportFrom))
                              and getattr(n, "module", None) not in ("yade.wrapper", "yade_scripts")
                              for a in n.names}
        self.globals = {g for n in ast.walk(self.main) if isinstance(n, ast.Global) for g in n.names}

    def engines(self) -> list[ast.Call]:
        out = []
        for n in ast.walk(self.main):
            if isinstance(n, ast.Assign) and any(isinstance(t, ast.Attribute) and t.attr == "engines"
                                                 for t in n.targets):
                v = n.value
                lists = [v] if isinstance(v, ast.List) else [x for x in (getattr(v, "left", None),
                                                                        getattr(v, "right", None))
                                                             if isinstance(x, ast.List)]
                for lst in lists:
                    out += [e for e in lst.elts if isinstance(e, ast.Call)]
        return out

    @staticmethod
    def name(call: ast.Call) -> str:
        return call.func.id if isinstance(call.func, ast.Name) else call.func.attr

    def functors(self) -> dict:
        got = {"bound": [], "ig2": [], "ip2": [], "law2": []}
        for e in self.engines():
            if self.name(e) == "InsertionSortCollider":
                got["bound"] = [self.name(c) for c in e.args[0].elts]
            if self.name(e) == "InteractionLoop":
                for key, lst in zip(("ig2", "ip2", "law2"), e.args):
                    got[key] = [self.name(c) for c in lst.elts]
        return got

    def builder_calls(self) -> list[str]:
        out = []
        for n in ast.walk(self.main):
            if (isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) and isinstance(n.func.value, ast.Name)
                    and n.func.attr.startswith("add_")):
                out.append(f"{n.func.value.id}.{n.func.attr}")
        return out

    def loaded_names(self) -> set:
        names = {n.id for n in ast.walk(self.tree) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
        for e in self.engines():           # PyRunner commands are code too
            for kw in e.keywords:
                if kw.arg == "command":
                    names |= {n.id for n in ast.walk(ast.parse(kw.value.value)) if isinstance(n, ast.Name)}
        return names

    def assigned_in_main(self) -> set:
        out = set()
        for n in ast.walk(self.main):
            if isinstance(n, ast.Assign):
                for t in n.targets:
                    out |= {x.id for x in ast.walk(t) if isinstance(x, ast.Name) and isinstance(x.ctx, ast.Store)}
        return out

    def method_calls(self, obj: str) -> list[tuple[str, list]]:
        return [(n.func.attr, [a.value for a in n.args if isinstance(a, ast.Constant)]) for n in ast.walk(self.main)
                if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute)
                and isinstance(n.func.value, ast.Name) and n.func.value.id == obj]


def _script(name):
    params = CASES[name].to_params(str(REPO))
    return params, Script(scene_script(params, REPO))


def _maybe_known(name, request):
    if name in KNOWN_MISSING:
        request.node.add_marker(pytest.mark.xfail(reason=KNOWN_MISSING[name], strict=True))


@pytest.mark.parametrize("name", sorted(CASES))
def test_bodies_are_exactly_what_the_scene_needs(name):
    params, s = _script(name)
    builders, _ = expected_bodies(params)
    assert sorted(s.builder_calls()) == sorted(builders)
    assert ("BreakageCallback" in s.loaded_names()) == params["breakage"]["enabled"]


@pytest.mark.parametrize("name", sorted(CASES))
def test_functors_are_exactly_those_the_bodies_need(name, request):
    _maybe_known(name, request)
    params, s = _script(name)
    need = needed_functors(params)
    got = s.functors()
    assert not need["missing"], f"no functor at all for pairs {need['missing']}"
    for key in ("bound", "ig2", "ip2", "law2"):
        extra = set(got[key]) - need[key]
        missing = need[key] - set(got[key])
        assert not extra, f"{name}: {key} functors nothing in the scene uses: {sorted(extra)}"
        assert not missing, f"{name}: {key} functors the scene's bodies need but the script lacks: {sorted(missing)}"
        assert len(got[key]) == len(set(got[key])), f"{name}: duplicate {key} functor"


def test_the_dispatch_model_finds_missing_functors():
    """The model is not vacuous: without the sphere-polyhedron Ip2 a rockfall lacks it."""
    need = needed_functors(CASES["rockfall"].to_params(str(REPO)))
    assert "Ip2_FrictMat_PolyhedraMat_FrictPhys" in need["ip2"]
    assert _dispatch("Ip2", "FrictMat", "ViscElMat") == "Ip2_FrictMat_FrictMat_FrictPhys"
    assert _dispatch("Ip2", "ViscElMat", "ViscElMat") == "Ip2_ViscElMat_ViscElMat_ViscElPhys"
    assert _dispatch("Law2", "ScGeom", "ViscElPhys", symmetric=False) == "Law2_ScGeom_ViscElPhys_Basic"
    assert _dispatch("Law2", "ScGeom", "FrictPhys", symmetric=False) == "Law2_ScGeom_FrictPhys_CundallStrack"
    only_anvil = needed_functors(CASES["drop_weight_particle_only"].to_params(str(REPO)))
    assert only_anvil["ig2"] == {"Ig2_Polyhedra_Polyhedra_PolyhedraGeom"}


#: the Python engines a scene may hold, and when: the rock contact law (always, between the
#: interaction loop and the integrator: its dashpot forces must be integrated in the same
#: step), the breakage callback (iff breakage is on), the stepping monitor (records, guards,
#: end condition; optional: a scene may instead monitor from a Python loop around O.run), the
#: rockfall's sleep control (the bed asleep while no rock body is near it, yade_scripts/flight.py)
PY_ENGINES = {"rock_contacts()": "always", "breakage()": "breakage", "monitor_step()": "optional",
              "sleep()": "rockfall"}


@pytest.mark.parametrize("name", sorted(CASES))
def test_engines_are_the_minimal_set(name):
    params, s = _script(name)
    names = [s.name(e) for e in s.engines()]
    assert [n for n in names if n != "PyRunner"] == ["ForceResetter", "InsertionSortCollider", "InteractionLoop",
                                                     "NewtonIntegrator"]
    commands = {}
    for pos, e in enumerate(s.engines()):
        kw = {k.arg: k.value for k in e.keywords}
        if s.name(e) == "PyRunner":
            cmd = kw["command"].value
            assert cmd in PY_ENGINES, f"{name}: PyRunner {cmd!r} has no role in this scene"
            assert cmd not in commands, f"{name}: PyRunner {cmd!r} twice"
            commands[cmd] = pos
            called = [n.func.id for n in ast.walk(ast.parse(cmd)) if isinstance(n, ast.Call)]
            assert called and all(c in s.globals for c in called), (name, called)
        if s.name(e) == "NewtonIntegrator":   # no local damping: rocks in flight are not damped
            assert isinstance(kw["damping"], ast.Constant) and kw["damping"].value == 0.0
    assert names.index("InteractionLoop") < commands["rock_contacts()"] < names.index("NewtonIntegrator")
    assert ("breakage()" in commands) == params["breakage"]["enabled"]
    assert ("sleep()" in commands) == (params["scene"] == "rockfall")


@pytest.mark.parametrize("name", sorted(CASES))
def test_nothing_created_or_imported_is_unused(name):
    params, s = _script(name)
    loaded = s.loaded_names()
    unused_wrapper = s.wrapper - loaded
    assert not unused_wrapper, f"{name}: yade.wrapper classes imported but unused: {sorted(unused_wrapper)}"
    unused_modules = s.modules - loaded
    assert not unused_modules, f"{name}: yade_scripts modules imported but unused: {sorted(unused_modules)}"
    unused_other = s.other_imports - loaded
    assert not unused_other, f"{name}: imports unused: {sorted(unused_other)}"
    unused_vars = s.assigned_in_main() - loaded
    assert not unused_vars, f"{name}: created in main() but never used: {sorted(unused_vars)}"


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_recorder_writes_its_output(name):
    params, s = _script(name)
    rec = dict(s.method_calls("recorder"))
    assert "record" in rec and rec.get("write") == ["energy.csv"]
    assert any(m == "write" for m, _ in s.method_calls("vtk"))
    assert any(m == "update" for m, _ in s.method_calls("monitor"))
    written = [a for m, a in s.method_calls("outputs") if m == "write_fragments_csv"]
    assert written == [["fragments.csv"]]
    if params["breakage"]["enabled"]:
        assert [m for m, _ in s.method_calls("breakage")] == ["finish"]
