"""Every choice of the pipeline, with its documented default. The report records the values used.

Defaults are the best measured on the reference files (see README's benchmark table). Each field
carries its option: the command-line flag, the domain of its values (type, range or choices) and
its meaning. That one table makes bin/shipmesh's arguments (app.pipeline), checks a dictionary
of options (``from_dict``) and gives the GUI task panel its ranges, so a value outside its
domain is refused where it is given, naming the option, the value and the range allowed.
"""

import dataclasses
import math

from . import profiles

ALGORITHMS = ("frontal-quad", "frontal", "delaunay", "meshadapt", "quasi-quad", "automatic")
RECOMBINATIONS = ("blossom", "blossom-full-quad", "simple", "simple-full-quad", "none")
FORMATS = ("msh", "bdf", "inp", "unv", "fcstd")


class OptionError(ValueError):
    """An option outside its domain; the message names the option, its value and the range."""


@dataclasses.dataclass(frozen=True)
class Domain:
    """The values an option takes: ``kind`` (float, int, str, bool) within [low, high] (an
    end excluded when open_low / open_high), or one of ``choices``; ``optional``: None too
    (derived by the pipeline); ``each``: a tuple of such values."""

    kind: type = float
    low: float = None
    high: float = None
    open_low: bool = False
    open_high: bool = False
    choices: tuple = ()
    optional: bool = False
    each: bool = False
    parser: object = None  # a str's check: a function raising ValueError for a bad value
    words: str = ""  # a str's domain in words, where it has no choices

    def allowed(self):
        """The domain in words, for messages and help."""
        text = self._item_allowed()
        return ("a comma-separated list, each " + text) if self.each else text

    def _item_allowed(self):
        if self.kind is bool:
            return "on or off"
        if self.choices:
            text = "one of " + ", ".join(self.choices)
        elif self.words:
            text = self.words
        elif self.low is not None and self.high is not None and not (
                self.open_low or self.open_high):
            text = "between {:g} and {:g}".format(self.low, self.high)
        else:
            text = " and ".join(
                part for part in (
                    None if self.low is None else "{} {:g}".format(
                        "more than" if self.open_low else "at least", self.low),
                    None if self.high is None else "{} {:g}".format(
                        "below" if self.open_high else "at most", self.high)) if part)
        return text

    def parse(self, text):
        """The value of a command-line word; OptionError's text without the option's name."""
        if self.each:
            return tuple(self._parse_one(t.strip()) for t in str(text).split(",") if t.strip())
        return self._parse_one(text)

    def _parse_one(self, text):
        if self.kind in (int, float):
            try:
                value = self.kind(text)
            except ValueError:
                raise OptionError("{!r} is not {} (allowed: {})".format(
                    text, "a whole number" if self.kind is int else "a number",
                    self._item_allowed())) from None
            return self._check_one(value)
        return self._check_one(text)

    def check(self, value):
        """``value`` if it lies in the domain, else OptionError (text without the name)."""
        if value is None and self.optional:
            return None
        if self.each:
            if not isinstance(value, (list, tuple)):
                raise OptionError("{!r} is not a list (allowed: {})".format(value,
                                                                            self.allowed()))
            return tuple(self._check_one(v) for v in value)
        return self._check_one(value)

    def _check_one(self, value):
        if self.kind is bool:
            if not isinstance(value, bool):
                raise OptionError("{!r} is not on or off (true/false)".format(value))
            return value
        if self.kind in (int, float):
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            if not numeric or (self.kind is int and not isinstance(value, int)):
                raise OptionError("{!r} is not {} (allowed: {})".format(
                    value, "a whole number" if self.kind is int else "a number",
                    self._item_allowed()))
            if not math.isfinite(value):
                raise OptionError("{!r} is not a finite number (allowed: {})".format(
                    value, self._item_allowed()))
            below = self.low is not None and (value <= self.low if self.open_low
                                              else value < self.low)
            above = self.high is not None and (value >= self.high if self.open_high
                                               else value > self.high)
            if below or above:
                raise OptionError("{:g} is out of range (allowed: {})".format(
                    value, self._item_allowed()))
            return self.kind(value)
        if not isinstance(value, str) or (self.choices and value not in self.choices):
            raise OptionError("{!r} is not {}".format(value, self._item_allowed()))
        if self.parser is not None:
            try:
                self.parser(value)
            except ValueError as exc:
                raise OptionError(str(exc)) from None
        return value


@dataclasses.dataclass(frozen=True)
class Option:
    """A field's entry in the table: its flag (for a switch, the flag that turns the default
    over), its domain, its unit and its meaning."""

    flag: str
    domain: Domain
    meaning: str
    unit: str = ""


def _option(default, flag, domain, meaning, unit=""):
    return dataclasses.field(default=default, metadata={
        "option": Option(flag, domain, meaning, unit)})


def _number(low=None, high=None, kind=float, **more):
    return Domain(kind=kind, low=low, high=high, **more)


SWITCH = Domain(kind=bool)


@dataclasses.dataclass
class MeshOptions:
    # Geometry refinement
    tolerance: float = _option(
        None, "--tolerance", _number(0.0, 1000.0, open_low=True, optional=True),
        "fuzzy Boolean tolerance; default: the dictionary's (1 mm)", "mm")
    web_strips: int = _option(
        4, "--web-strips", _number(1, 64, kind=int),
        "strips a web is split into along its length (DOMAIN.md: 4)")
    web_ratio: float = _option(
        4.0, "--web-ratio", _number(1.0, 1000.0, open_low=True),
        "long/short side above which a plate without a kind (a FreeCAD face) is a web")
    virtual_stiffeners: bool = _option(
        True, "--no-virtual-stiffeners", SWITCH,
        "lines across a web beside each opening")
    snap_strip_corners: float = _option(
        0.35, "--snap-strip-corners", _number(0.0, 0.5, open_high=True),
        "where webs of other strip heights meet, a strip corner (webs given as strips: "
        "core.junctions) or a strip line's end (webs split here: app.refine.snap_strip_ends) "
        "closer than this many strip widths to the other web's strip line moves onto it "
        "(0: off)")
    sharp_corners: float = _option(
        0.2357, "--sharp-corners", _number(0.0, 1.0, open_high=True),
        "an opening's corner arcs of a radius below this many minimum sizes are meshed as "
        "sharp corners (core.corners: below 1 / (3 sqrt 2) = 0.2357 their one chord breaks "
        "the class edge ratio beside an element of the minimum size; 0: off)")
    # corpus CI seeds: mean lambda 91.41 -> 91.57 at 0.2357 (10 better, 11 same, none worse);
    # 0.25: 91.61; 0.5: 91.76 but seed 15 -0.27
    # G1: 12 corners and 8 line ends, lambda 97.5 -> 98.4, tau 2.4 -> 1.8 (0.25: 97.9; 0.5:
    # 98.0, tau 1.5, with corners only); two whole webs, 450 and 400 mm, at a corner: 94.4 -> 99.4
    align_junctions: bool = _option(
        False, "--align-junctions", SWITCH,
        "split rectangles so opposite sides share T-junctions")
    # near the expert's mesh at its count (G1 18,146 elements, lambda 99.0, xi 88.5, tau 1.9;
    # G2 13,539, 98.1; W1 23,400, 95.6), so not the default (the count is 12,000)
    opening_rings: bool = _option(
        False, "--opening-rings", SWITCH,
        "structured rings round web openings: a box of 4 mapped blocks with 45 degree "
        "diagonals (core.rings, docs/SIZING.md section 7)")
    # the bundled sample at 8k: lambda 79.8 -> 96.5 but 4,594 -> 8,109 elements (density 0.81
    # -> 1.43); G2 98.2 -> 97.6; the corpus CI seeds -0.8 to +0.6: not yet the default
    # Sizing (mm); None: derived from the web heights as DOMAIN.md says
    min_size: float = _option(
        None, "--min-size", _number(0.0, 1e5, open_low=True, optional=True),
        "minimum element size; default: the mean web strip width", "mm")
    max_size: float = _option(
        None, "--max-size", _number(0.0, 1e5, open_low=True, optional=True),
        "maximum element size, not below the minimum; default: 1.5 x the minimum", "mm")
    size_factor: float = _option(
        1.0, "--size-factor", _number(0.05, 20.0), "multiplies both element sizes")
    web_size: str = _option(
        "auto", "--web-size", Domain(kind=str, choices=("auto", "strip", "coarse")),
        "webs split here meshed at the strip width (strip) or at the maximum size along "
        "their length (coarse); auto: coarse, as every other plate (docs/SIZING.md)")
    # auto sizes a structure drawn with whole webs (FreeCAD) as the same one given as strips
    # (JSON): the strips give the 4 elements over the height, the length takes the coarse size
    opening_segments: int = _option(
        6, "--opening-segments", _number(3, 256, kind=int),
        "at least this many segments around an opening, per full circle of its arcs (fewer: "
        "coarser openings, more regular quads around them)")
    # 6 (a hexagon, its sides as long as the radius: 16 mm off a 240 mm circle) against 8
    # (an octagon, sides 0.77 r): corpus CI seeds mean lambda 91.57 -> 91.87, 18 better, 3 the
    # same, none worse; the bundled sample 75.4 -> 86.1 (12,608 -> 10,515 elements); the
    # openings test 80.0 -> 83.5 (but its web 66.7 -> 63.6: 32 -> 28 non-conforming of 96 -> 77
    # elements); G1, G2, designer G1 / G2 the same; W1 97.84 -> 97.82 (114 -> 115
    # non-conforming, 5,286 -> 5,267 elements). docs/SIZING.md, rule 3
    # Gmsh
    algorithm: str = _option(
        "frontal-quad", "--algorithm", Domain(kind=str, choices=ALGORITHMS),
        "Gmsh 2D algorithm")
    recombination: str = _option(
        "blossom", "--recombination", Domain(kind=str, choices=RECOMBINATIONS),
        "triangle pairing into quads")
    recombination_fallback: bool = _option(
        True, "--no-recombination-fallback", SWITCH,
        "remesh bad unstructured faces with the other recombination (Blossom <-> simple) and "
        "keep whichever measured better, face by face")
    poor_faces: bool = _option(
        True, "--no-poor-faces", SWITCH,
        "mesh again, with MeshAdapt and Delaunay, the free faces still poor after the other "
        "recombination and Frontal (one in 20 of their elements non-conforming), "
        "and keep the mesh with the fewest non-conforming elements (core.mesher.poor_opinions)")
    graded_sizes: bool = _option(
        False, "--graded-sizes", SWITCH,
        "grade the free faces round openings from their finely spaced curves (the "
        "opening's arcs, a junction's short pieces) at 1.5 per element up to the coarse size, "
        "along the curves that bound no mapped face; Gmsh carries the boundary's sizes inside "
        "(docs/SIZING.md section 11)")
    # the bundled sample 95.5 -> 97.2 and the openings test 93.6 -> 96.7, but at 10-13 % more
    # elements, xi 2 to 7 points lower, corpus seed 1001's red higher: not yet the default
    node_relocation: bool = _option(
        True, "--no-node-relocation", SWITCH,
        "move the inner nodes of non-conforming elements of free planar faces, one at a time, "
        "to where their elements best meet the class limits (angles 45-135 degrees, edge "
        "ratio), and slide the nodes of a curve of one or two faces (an opening's outline, a "
        "free edge, a strip line, a stiffener's line; no junction) along it (core.relocation)")
    regularity_pass: bool = _option(
        True, "--no-regularity-pass", SWITCH,
        "after node relocation, move the nodes of irregular quads (an angle outside 80-100 "
        "degrees) toward regular ones by the same score, which never makes an element "
        "non-conforming for fewer than 10 quads made regular (G1: xi 82.5 -> 86.5, +0.4 s)")
    transfinite: bool = _option(
        True, "--no-transfinite", SWITCH,
        "mapped (structured) quads on 4-sided rectangular faces")
    loose_strip_ends: bool = _option(
        True, "--no-loose-strip-ends", SWITCH,
        "a mapped strip whose ends carry junctions of webs of another strip height keeps its "
        "long sides matched and aligned but is meshed free, one element across instead of two "
        "(off: mapped whole)")
    # G1 12,950 -> 11,000 elements (see core.mesher.loose_ended)
    align_nodes: bool = _option(
        True, "--no-align-nodes", SWITCH,
        "move curve nodes so opposite sides of mapped faces agree (T-junctions otherwise shear "
        "the grid; faces still sheared more than 35 degrees are meshed free)")
    reuse_congruent: bool = _option(
        True, "--no-reuse-congruent", SWITCH,
        "a free face whose boundary nodes are another's moved rigidly takes a moved copy of "
        "that face's mesh instead of being meshed (core.congruent)")
    smoothing: int = _option(
        5, "--smoothing", _number(0, 100, kind=int), "Laplacian smoothing passes")
    optimize: str = _option(
        "none", "--optimize", Domain(kind=str, choices=("none", "laplace2d", "relocate2d")),
        "Gmsh optimisation pass after meshing")
    refinement_sequence: tuple = _option(
        (), "--refinement-sequence", _number(0.2, 5.0, each=True),
        "size factors of boundary-controlled refinements to try after the first mesh (e.g. "
        "0.9,0.8); the most regular quads within 1 point of xi, then the fewest nodes, is kept")
    # the 21 corpus CI seeds at 0.9,0.8: lambda -0.25..+4.4 but elements +0..29 %, time 2-3x:
    # quality bought with elements, so off (docs/SIZING.md section 8)
    processes: int = _option(
        2, "--processes", _number(1, 64, kind=int),
        "Gmsh processes meshing parts of the model at once (1: in process)")
    time_limit: float = _option(
        None, "--time-limit", _number(0.0, 1e6, open_low=True, optional=True),
        "time the whole run may take before it stops with exit code 3; default: 120 s plus "
        "0.1 s per point, rod and opening, more at size factors below 1", "s")
    max_elements: int = _option(
        5_000_000, "--max-elements", _number(1, 10 ** 9, kind=int),
        "elements a run may make: the sizing model's upper estimate, made before meshing "
        "(core.bounds), above this or above the memory available refuses the run at once")
    # Quality
    degenerate_angle: float = _option(
        20.0, "--degenerate-angle", _number(0.0, 60.0, open_low=True),
        "a triangle with a smaller angle is degenerate", "degrees")
    degenerate_ratio: float = _option(
        0.1, "--degenerate-ratio", _number(0.0, 1.0, open_low=True),
        "a triangle with a smaller shortest/longest edge is degenerate")
    # Outputs
    formats: tuple = _option(
        ("msh",), "--format", Domain(kind=str, choices=FORMATS, each=True),
        "exports beside the report")
    render: bool = _option(
        True, "--no-render", SWITCH, "report.html carries a rendered view of the mesh")
    # Solver model (exports): what the input leaves out
    default_thickness: float = _option(
        10.0, "--default-thickness", _number(0.0, 1000.0, open_low=True),
        "thickness of the plates the input gives none (listed in report.json and on stderr)",
        "mm")
    default_profile: str = _option(
        None, "--default-profile", Domain(kind=str, optional=True, parser=profiles.parse,
                                          words=profiles.FORMS),
        "profile of the stiffeners the input gives neither a profile nor a section; default: "
        "a 200 x 10 mm flat bar on the plate's mid-surface")

    def to_dict(self):
        data = dataclasses.asdict(self)
        data["formats"] = list(self.formats)
        return data

    @classmethod
    def from_dict(cls, data):
        """Options from a dictionary of fields, each checked against its domain (OptionError
        names the field)."""
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(data) - fields
        if unknown:
            raise OptionError("unknown mesh option {}".format(", ".join(sorted(unknown))))
        values = dict(data)
        for name in ("formats", "refinement_sequence"):
            if isinstance(values.get(name), list):
                values[name] = tuple(values[name])
        options = cls(**values)
        options.validate(by="field")
        return options

    def validate(self, by="flag"):
        """Check every field against its domain, and the minimum size against the maximum;
        OptionError names the option by its flag or its field (``by``)."""
        for name, option in OPTIONS.items():
            label = option.flag if by == "flag" and option.domain.kind is not bool else name
            try:
                setattr(self, name, option.domain.check(getattr(self, name)))
            except OptionError as exc:
                raise OptionError("{}: {}".format(label, exc)) from None
        if self.min_size is not None and self.max_size is not None and (
                self.max_size < self.min_size):
            names = ("--max-size", "--min-size") if by == "flag" else ("max_size", "min_size")
            raise OptionError("{}: {:g} is below {} {:g} (allowed: at least the minimum "
                              "size)".format(names[0], self.max_size, names[1], self.min_size))
        return self


OPTIONS = {f.name: f.metadata["option"] for f in dataclasses.fields(MeshOptions)}
