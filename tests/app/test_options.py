"""Options checked where they are given, from one table (core.options.OPTIONS)."""

import dataclasses
import pathlib
import subprocess
import sys

import pytest

from freecad_shipmesh.app import pipeline
from freecad_shipmesh.core.options import OPTIONS
from freecad_shipmesh.core.options import MeshOptions
from freecad_shipmesh.core.options import OptionError

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = [sys.executable, str(ROOT / "bin" / "shipmesh"), "mesh"]


def test_every_field_has_its_flag_domain_and_meaning():
    names = [f.name for f in dataclasses.fields(MeshOptions)]
    assert list(OPTIONS) == names
    flags = [o.flag for o in OPTIONS.values()]
    assert len(set(flags)) == len(flags)
    defaults = MeshOptions()
    for name, option in OPTIONS.items():
        assert option.meaning and option.flag.startswith("--")
        assert option.domain.check(getattr(defaults, name)) == getattr(defaults, name), name


def every_field_changed():
    return MeshOptions(tolerance=0.5, min_size=40.0, max_size=90.0, size_factor=0.8,
                       web_strips=3, web_ratio=5.0, algorithm="frontal",
                       recombination="simple", smoothing=2, optimize="laplace2d",
                       degenerate_angle=15.0, degenerate_ratio=0.2, web_size="coarse",
                       processes=1, refinement_sequence=(0.9, 0.8), transfinite=False,
                       align_nodes=False, recombination_fallback=False, poor_faces=False,
                       node_relocation=False, regularity_pass=False,
                       time_limit=300.0,
                       max_elements=1000, reuse_congruent=False, loose_strip_ends=False,
                       virtual_stiffeners=False,
                       align_junctions=True, opening_rings=True, graded_sizes=True, render=False,
                       formats=("msh", "bdf"),
                       opening_segments=10, snap_strip_corners=0.2, sharp_corners=0.3,
                       default_thickness=12.0,
                       default_profile="HP200x10")


def test_the_command_line_of_options_gives_them_back():
    chosen = every_field_changed()
    default = MeshOptions()
    assert [f.name for f in dataclasses.fields(MeshOptions)
            if getattr(chosen, f.name) == getattr(default, f.name)] == []
    for options in (default, chosen):
        args = pipeline.build_parser().parse_args(
            ["mesh", "in.json", "-o", "out"] + pipeline.option_arguments(options))
        assert pipeline.options_from_args(args) == options
        assert MeshOptions.from_dict(options.to_dict()) == options


@pytest.mark.parametrize("args, allowed", [
    (["--size-factor", "0"], "between 0.05 and 20"),
    (["--size-factor", "-1"], "between 0.05 and 20"),
    (["--min-size", "nan"], "more than 0"),
    (["--min-size", "-5"], "more than 0"),
    (["--time-limit", "inf"], "more than 0"),
    (["--web-strips", "0"], "between 1 and 64"),
    (["--web-strips", "-3"], "between 1 and 64"),
    (["--smoothing", "-1"], "between 0 and 100"),
    (["--degenerate-angle", "nan"], "at most 60"),
    (["--tolerance", "0"], "more than 0"),
    (["--web-strips", "2.5"], "a whole number"),
    (["--format", "msh,xyz"], "one of msh, bdf, inp, unv"),
    (["--refinement-sequence", "0.9,x"], "between 0.2 and 5"),
    (["--max-size", "5", "--min-size", "10"], "at least the minimum size")])
def test_a_value_outside_its_domain_exits_2_in_one_line_naming_option_value_and_range(
        tmp_path, args, allowed):
    done = subprocess.run(CLI + [str(tmp_path / "in.json"), "-o", str(tmp_path / "out")]
                          + args, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert args[0] in lines[0] and args[1].split(",")[-1] in lines[0] and allowed in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("field, value", [
    ("size_factor", 0), ("min_size", float("nan")), ("time_limit", float("inf")),
    ("web_strips", 1.5), ("smoothing", True), ("algorithm", "fast"), ("formats", "msh"),
    ("tolerance", -1.0), ("degenerate_ratio", 2.0)])
def test_a_dictionary_of_options_is_checked_by_field(field, value):
    data = MeshOptions().to_dict()
    data[field] = value
    with pytest.raises(OptionError, match="^{}: ".format(field)):
        MeshOptions.from_dict(data)


def test_the_range_words_say_which_ends_are_allowed():
    assert OPTIONS["snap_strip_corners"].domain.allowed() == "at least 0 and below 0.5"
    assert OPTIONS["tolerance"].domain.allowed() == "more than 0 and at most 1000"
    assert OPTIONS["snap_strip_corners"].domain.check(0.0) == 0.0
    with pytest.raises(OptionError):
        OPTIONS["snap_strip_corners"].domain.check(0.5)
