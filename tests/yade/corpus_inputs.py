"""The inputs of the error corpus (tests/yade/test_error_corpus.py): the command lines its cases start
from and every file they name, written under each case's directory."""
from __future__ import annotations

import textwrap
from pathlib import Path

import corpus_support as cs

RUN = ["run", "rockfall", "--lithology", "limestone", "--height", "2", "--out", "{t}/o", "--quiet"]
RUN1 = RUN + ["--block-size", "1"]
DW = ["run", "drop-weight", "--lithology", "limestone", "--out", "{t}/o", "--quiet"]
DW1 = DW + ["--particle-size", "0.02", "--velocity", "2"]
SWEEP_OK = """[sweep]\nscene = "rockfall"\nlithologies = ["limestone"]\n[grid]\nblock_size_m = [0.5]\nheight_m = [2.0]\n"""
SCENE_OK = 'scene = "rockfall"\nlithology = "limestone"\nblock_size_m = 0.5\nheight_m = 2.0\n'
DEEP = "[" * 2000 + "]" * 2000
LONG = "n" * 300                     # a name longer than any file system's 255 bytes
ANALYZE = ["analyze", "{run}", "--out", "{t}/a", "--no-figures", "--n-boot", "0"]
RESUME = ["sweep", "{sweep_file}", "--out", "{sweep}", "--no-progress", "--no-figures"]


def write_inputs(t: Path) -> None:
    """Every file the cases name, under ``t``."""
    (t / "AFILE").write_text("not a directory\n")
    (t / "adir").mkdir()
    (t / "binary.toml").write_bytes(b"\xff\xfe\x00\x01binary")
    (t / "binary.csv").write_bytes(b"\xff\xfe\x00\x01binary")
    w = lambda name, text: (t / name).write_text(textwrap.dedent(text))  # noqa: E731
    w("sub.toml", SCENE_OK + '[whatever]\nblock_size_m = 1e-9\n')
    w("two_tables.toml", SCENE_OK + '[a]\nbed_size_ratio = 4.0\n[b]\nbed_size_ratio = 5.0\n')
    w("nested.toml", SCENE_OK + '[a.b]\nbed_size_ratio = 4.0\n')
    w("small_block.toml", SCENE_OK.replace("0.5", "0.01"))
    w("unknown_key.toml", SCENE_OK + 'bed_ratio = 4\n')
    w("scene_string_size.toml", SCENE_OK.replace("0.5", '"0.5"'))
    w("scene_underscore_size.toml", SCENE_OK.replace("0.5", '"0_5"'))
    w("scene_arabic_seed.toml", SCENE_OK + 'seed = "١"\n')
    w("scene_deep.toml", SCENE_OK + f"shape_n_vertices = {DEEP}\n")
    w("scene_tiny_safety.toml", SCENE_OK + "timestep_safety = 1e-320\n")
    w("scene_record_1e18.toml", SCENE_OK + "record_period_steps = 1e18\n")
    w("scene_d0_1e308.toml", SCENE_OK + "size_law_d0_m = 1e308\n")
    w("scene_seed_inf.toml", SCENE_OK + "seed = inf\n")
    w("grid_ok.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5]\nheight_m = [2.0]\n')
    w("grid_unknown.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5]\nheight_m = [2.0]\nseeds = [1]\n')
    w("grid_tiny.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5, 1e-6]\nheight_m = [2.0]\n')
    w("grid_chalk.toml", 'lithologies = ["limestone", "chalk"]\nblock_size_m = [0.5]\nheight_m = [2.0]\n')
    w("grid_nan.toml", 'lithologies = ["limestone"]\nblock_size_m = [0.5]\nheight_m = [2.0, nan]\n')
    w("grid_deep.toml", f'lithologies = ["limestone"]\nblock_size_m = {DEEP}\nheight_m = [2.0]\n')
    head = '[sweep]\nscene = "rockfall"\n'
    w("sw_grid_dir.toml", head + 'lithologies = ["limestone"]\ngrid_file = "adir"\n')
    w("sw_grid_missing.toml", head + 'lithologies = ["limestone"]\ngrid_file = "nowhere.toml"\n')
    w("sw_grid_binary.toml", head + 'grid_file = "binary.toml"\n')
    w("sw_grid_unknown.toml", head + 'grid_file = "grid_unknown.toml"\n')
    w("sw_grid_tiny.toml", head + 'grid_file = "grid_tiny.toml"\n')
    w("sw_grid_chalk.toml", head + 'grid_file = "grid_chalk.toml"\n')
    w("sw_grid_nan.toml", head + 'grid_file = "grid_nan.toml"\n')
    w("sw_grid_deep.toml", head + 'grid_file = "grid_deep.toml"\n')
    w("sw_grid_fifo.toml", head + 'grid_file = "fifo.toml"\n')
    w("sw_grid_and_inline.toml", head + 'grid_file = "grid_ok.toml"\n[grid]\nheight_m = [5.0]\n')
    w("sw_liths_twice.toml", head + 'lithologies = ["ls_sandstone"]\ngrid_file = "grid_ok.toml"\n')
    w("sw_huge_count.toml", SWEEP_OK + "[replicates]\ncount = 100000000\n")
    w("sw_many_points.toml", SWEEP_OK.replace("[0.5]", "[0.5, 1.0]") + "[replicates]\ncount = 6000\n")
    w("sw_tiny_block.toml", SWEEP_OK.replace("[0.5]", "[0.5, 1e-6]"))
    w("sw_bad_fidelity.toml", SWEEP_OK + "[fidelity]\nbed_size_ratio = 80.0\n")
    w("sw_ok.toml", SWEEP_OK)
    w("sw_deep.toml", SWEEP_OK + f"[fidelity]\nshape_n_vertices = {DEEP}\n")
    w("sw_tiny_safety.toml", SWEEP_OK + "[fidelity]\ntimestep_safety = 1e-320\n")
    w("sw_tiny_overlap.toml", SWEEP_OK + "[fidelity]\noverlap_per_step_fraction = 1e-300\n")
    w("sw_record_1e18.toml", SWEEP_OK + "[fidelity]\nrecord_period_steps = 1000000000000000000\n")
    w("sw_breakage_2e63.toml", SWEEP_OK + "[fidelity]\nbreakage_period_steps = 9223372036854775807\n")
    w("sw_override_period.toml", SWEEP_OK + '[[override]]\nmatch = { height_m = 2.0 }\nfidelity = { '
                                            'breakage_period_steps = 1e18 }\n')
    w("sw_d0_1e308.toml", SWEEP_OK + "[fidelity]\nsize_law_d0_m = 1e308\n")
    w("sw_string_size.toml", SWEEP_OK.replace("[0.5]", '["0_5"]'))
    w("sw_string_timeout.toml", SWEEP_OK.replace('"rockfall"\n', '"rockfall"\ntimeout_s = "inf"\n', 1))
    w("sw_string_count.toml", SWEEP_OK + '[replicates]\ncount = "5"\n')
    w("sw_seed_2e63.toml", SWEEP_OK + "[replicates]\nfirst_seed = 9223372036854775807\ncount = 2\n")
    w("sw_first_seed_inf.toml", SWEEP_OK + "[replicates]\nfirst_seed = inf\n")
    w("sw_timeout_inf.toml", SWEEP_OK.replace('"rockfall"\n', '"rockfall"\ntimeout_s = inf\n', 1))
    w("ibsd_huge.csv", "volume_m3\n0.1\n0.2\n1e12\n")
    w("ibsd_tiny.csv", "volume_m3\n0.1\n1e-30\n")
    w("ibsd_text.csv", "volume_m3\n0.1\nbig\n")
    w("ibsd_doubled.csv", "volume_m3,volume_m3\n0.1,0.2\n0.3,0.4\n")
    w("ibsd_underscore.csv", "volume_m3\n0.1\n0_5\n")
    (t / "ibsd_20000.csv").write_text("volume_m3\n" + "0.5\n" * 20000)
    (t / "ibsd_9000.csv").write_text("volume_m3\n" + "0.5\n" * 9000)
    w("ref_no_size.csv", "specific_energy_j_per_kg,trials,breaks\n10,5,1\n20,5,3\n")
    w("ref_doubled.csv", "specific_energy_j_per_kg,trials,breaks,trials\n10,5,1,5\n20,5,3,5\n")
    cs.special_files(t)
