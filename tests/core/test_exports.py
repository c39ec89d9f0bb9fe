"""Exports read back by independent readers (pyNastran, meshio, Gmsh), and a CalculiX solve of a
clamped square plate against plate theory, bare and stiffened."""

import dataclasses
import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from freecad_shipmesh.core import exports
from freecad_shipmesh.core.dictionary import ElementDictionary
from freecad_shipmesh.core.dictionary import Rod
from freecad_shipmesh.core.mesh import ShellMesh

gmsh = pytest.importorskip("gmsh")

A = 1000.0  # mm, plate side
T = 10.0  # mm, plate thickness
Q = 0.01  # MPa, pressure
E, NU = exports.STEEL.youngs, exports.STEEL.poisson


def gmsh_shell_mesh(build, beam_curves=(), thickness=None, recombine=True):
    """Mesh what ``build()`` adds to a fresh Gmsh model; every surface is a plate, beams on the
    curves ``beam_curves(model)`` returns (one rod each). Transfinite where ``build`` set it."""
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("test")
        surfaces, rod_curves = build(gmsh.model, recombine)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
        index[tags.astype(np.int64)] = np.arange(len(tags))
        quads, quad_plate, tris, tri_plate = [], [], [], []
        for k, s in enumerate(surfaces):
            for gtype, width, out, owner in ((3, 4, quads, quad_plate), (2, 3, tris, tri_plate)):
                _, conn = gmsh.model.mesh.getElementsByType(gtype, s)
                conn = index[conn.astype(np.int64)].reshape(-1, width)
                out.append(conn)
                owner.append(np.full(len(conn), k))
        beams, beam_rod = [], []
        for r, c in enumerate(rod_curves):
            _, conn = gmsh.model.mesh.getElementsByType(1, c)
            conn = index[conn.astype(np.int64)].reshape(-1, 2)
            beams.append(conn)
            beam_rod.append(np.full(len(conn), r))
    finally:
        gmsh.finalize()
    n_plates = len(surfaces)
    if thickness is None:
        thickness = [T] * n_plates
    return ShellMesh(
        nodes=coords.reshape(-1, 3), quads=np.concatenate(quads),
        triangles=np.concatenate(tris), beams=np.concatenate(beams) if beams else [],
        quad_plate=np.concatenate(quad_plate), triangle_plate=np.concatenate(tri_plate),
        beam_rod=np.concatenate(beam_rod) if beam_rod else [],
        plate_ids=["plate{}".format(k) for k in range(n_plates)], plate_kind=["plate"] * n_plates,
        plate_thickness=thickness,
        rod_ids=["stiffener{}".format(r) for r in range(len(rod_curves))],
        rod_kind=["stiffener"] * len(rod_curves),
    )


def _transfinite(model, n, size):
    for _, c in model.getEntities(1):
        box = model.getBoundingBox(1, c)
        length = max(box[3] - box[0], box[4] - box[1], box[5] - box[2])
        model.mesh.setTransfiniteCurve(c, int(round(n * length / size)) + 1)


def square_plate(n=20, stiffeners=0, thickness=None):
    """The a x a plate, n x n structured quads; with stiffeners, the plate is split by lines
    across it (y = a/2, or a/3 and 2a/3) whose 1D mesh becomes the stiffener beams."""
    def build(model, recombine):
        occ = model.occ
        cuts = [A * (k + 1) / (stiffeners + 1) for k in range(stiffeners)]
        edges = [0.0] + cuts + [A]
        strips = [occ.addRectangle(0, y0, 0, A, y1 - y0) for y0, y1 in zip(edges[:-1], edges[1:])]
        if len(strips) > 1:
            occ.fragment([(2, strips[0])], [(2, s) for s in strips[1:]])
        occ.synchronize()
        _transfinite(model, n, A)
        surfaces = sorted(s for _, s in model.getEntities(2))
        for s in surfaces:
            model.mesh.setTransfiniteSurface(s)
            model.mesh.setRecombine(2, s)
        rods = []
        for y in cuts:
            for _, c in model.getEntities(1):
                box = model.getBoundingBox(1, c)
                if abs(box[1] - y) < 1e-6 and abs(box[4] - y) < 1e-6:
                    rods.append(c)
        return surfaces, rods

    return gmsh_shell_mesh(build, thickness=thickness)


def stiffened_panel():
    """A deck split in two plates (10 mm and no thickness), a triangulated web hanging under
    the split line, and a stiffener on that line: quads, triangles, beams and a T-junction."""
    def build(model, recombine):
        occ = model.occ
        d1 = occ.addRectangle(0, 0, 0, A, A / 2)
        d2 = occ.addRectangle(0, A / 2, 0, A, A / 2)
        web = occ.addRectangle(0, -200.0, 0, A, 200.0)
        occ.rotate([(2, web)], 0, 0, 0, 1, 0, 0, math.pi / 2)
        occ.translate([(2, web)], 0, A / 2, 0)
        occ.fragment([(2, d1), (2, d2)], [(2, web)])
        occ.synchronize()
        surfaces = sorted(s for _, s in model.getEntities(2))
        for s in surfaces:
            box = model.getBoundingBox(2, s)
            if box[5] - box[2] < 1e-6:  # deck plates: structured quads
                model.mesh.setTransfiniteSurface(s)
                model.mesh.setRecombine(2, s)
        for _, c in model.getEntities(1):
            box = model.getBoundingBox(1, c)
            length = max(box[3] - box[0], box[4] - box[1], box[5] - box[2])
            model.mesh.setTransfiniteCurve(c, int(round(10 * length / A)) + 1)
        rods = [c for _, c in model.getEntities(1)
                if abs(model.getBoundingBox(1, c)[1] - A / 2) < 1e-6
                and abs(model.getBoundingBox(1, c)[4] - A / 2) < 1e-6
                and abs(model.getBoundingBox(1, c)[2]) < 1e-6
                and abs(model.getBoundingBox(1, c)[5]) < 1e-6]
        return surfaces, rods

    mesh = gmsh_shell_mesh(build, thickness=[10.0, np.nan, 8.0])
    assert len(mesh.triangles) and len(mesh.quads) and len(mesh.beams)
    return mesh


@pytest.fixture(scope="module")
def panel():
    return stiffened_panel()


def expected_thickness(mesh):
    t = np.where(np.isfinite(mesh.plate_thickness), mesh.plate_thickness,
                 exports.DEFAULT_THICKNESS)
    return np.concatenate([t[mesh.quad_plate], t[mesh.triangle_plate]])


# ----------------------------------------------------------------------------------------------
# Nastran


def test_nastran_real_fields():
    cases = [0.0, -0.0, 206000.0, 0.3, 7.85e-9, 1.0 / 3.0, -1.0 / 3.0, 6666666.667, 1e-20,
             -123456789.0, 12345678901.0, 10.0, 64566.67]
    for value in cases:
        text = exports.nastran_real(value)
        assert len(text) <= 8, text
        assert "." in text, text
        assert not re.match(r"^-0?\.0*(E.*)?$", text), text
        assert float(text.replace("E", "e")) == pytest.approx(value, rel=5e-4, abs=1e-30)
    assert exports.nastran_real(-0.0) == "0."
    assert exports.nastran_real(7.85e-9) == "7.85E-9"


def test_nastran_reads_back_with_pynastran(panel, tmp_path):
    bdf_mod = pytest.importorskip("pyNastran.bdf.bdf")
    path = tmp_path / "panel.bdf"
    summary = exports.export(panel, path)
    assert summary["format"] == "nastran"
    assert summary["default_thickness_plates"] == ["plate1"]
    assert summary["default_section_rods"] == ["stiffener0"]
    model = bdf_mod.BDF(debug=None)
    model.read_bdf(str(path), xref=True, punch=True)
    assert len(model.nodes) == len(panel.nodes)
    cards = model.card_count
    assert cards["CQUAD4"] == len(panel.quads)
    assert cards["CTRIA3"] == len(panel.triangles)
    assert cards["CBAR"] == len(panel.beams)
    xyz = np.array([model.nodes[i + 1].xyz for i in range(len(panel.nodes))])
    np.testing.assert_allclose(xyz, panel.nodes, atol=1e-6)
    # thickness per shell element through its PSHELL
    thickness = expected_thickness(panel)
    for eid in range(1, panel.n_shells + 1):
        element = model.elements[eid]
        assert element.pid_ref.t == pytest.approx(thickness[eid - 1])
        assert element.pid_ref.mid2 == element.pid_ref.mid1 == 1
    conn = np.array([model.elements[i + 1].node_ids for i in range(len(panel.quads))]) - 1
    np.testing.assert_array_equal(conn, panel.quads)
    # beams share shell nodes, carry the default flat bar and an orientation off their axis
    shell_nodes = set()
    for eid in range(1, panel.n_shells + 1):
        shell_nodes.update(model.elements[eid].node_ids)
    bar = exports.DEFAULT_SECTION
    for k in range(len(panel.beams)):
        element = model.elements[panel.n_shells + k + 1]
        assert set(element.node_ids) <= shell_nodes
        prop = element.pid_ref
        assert prop.A == pytest.approx(bar["area"], rel=1e-6)
        assert prop.i1 == pytest.approx(bar["iy"], rel=1e-6)
        assert prop.i2 == pytest.approx(bar["iz"], rel=1e-6)
        assert prop.j == pytest.approx(bar["j"], rel=1e-6)
        axis = np.subtract(*[model.nodes[n].xyz for n in element.node_ids[::-1]])
        v = np.asarray(element.x, dtype=float)
        assert abs(np.dot(v, axis)) < 1e-4 * np.linalg.norm(axis)
        assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-4)
    material = model.materials[1]
    assert material.e == pytest.approx(206000.0)
    assert material.nu == pytest.approx(0.3)
    assert material.rho == pytest.approx(7.85e-9)


def test_nastran_fields_are_strict(panel, tmp_path):
    path = tmp_path / "panel.bdf"
    exports.write_nastran(panel, path)
    text = path.read_text()
    assert all(len(line) <= 80 for line in text.splitlines())
    assert "," not in re.sub(r"^\$.*$", "", text, flags=re.M)
    assert "\t" not in text
    negative_zero = re.compile(r"(?<![0-9.])-0?\.0*(E[+-]?\d+)?(?![0-9])")
    large = False
    for line in text.splitlines():
        if line.startswith("$") or not line.strip():
            continue
        if large:  # the continuation of a GRID*: '*' then one 16-character field
            assert line.startswith("*") and len(line) <= 24, line
            fields = [line[8:24]]
            large = False
        elif line.startswith("GRID*"):
            assert len(line) <= 72, line
            fields = [line[8 + 16 * k:24 + 16 * k] for k in range(4)]
            large = True
        else:
            assert len(line) <= 80, line
            assert line[:8].strip().isalnum(), line
            fields = [line[k:k + 8] for k in range(8, len(line), 8)]
        for field in fields:
            value = field.strip()
            if not value:
                continue
            assert " " not in value, (line, field)
            assert not negative_zero.fullmatch(value), line
            if re.fullmatch(r"-?\d+", value):
                continue
            assert "." in value, (line, field)
            float(value.replace("E", "e"))


def test_nastran_uses_dictionary_sections_and_thickness(panel, tmp_path):
    bdf_mod = pytest.importorskip("pyNastran.bdf.bdf")
    section = {"area": 3000.0, "iy": 9.0e6, "iz": 2.5e4, "j": 1.0e5}
    dictionary = ElementDictionary(rods={"stiffener0": Rod("stiffener0", ("a", "b"),
                                                           section=section)})
    path = tmp_path / "sections.bdf"
    summary = exports.write_nastran(panel, path, dictionary=dictionary, default_thickness=7.0)
    assert summary["default_section_rods"] == []
    model = bdf_mod.BDF(debug=None)
    model.read_bdf(str(path), xref=True, punch=True)
    bar = model.elements[panel.n_shells + 1].pid_ref
    assert (bar.A, bar.i1, bar.i2, bar.j) == pytest.approx((3000.0, 9.0e6, 2.5e4, 1.0e5))
    t = [model.elements[i + 1].pid_ref.t for i in np.flatnonzero(panel.quad_plate == 1)]
    assert t and set(t) == {7.0}


# ----------------------------------------------------------------------------------------------
# Abaqus / CalculiX


def _shell_sections(text):
    """{elset: thickness} from the *SHELL SECTION blocks of an .inp."""
    out = {}
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if line.upper().startswith("*SHELL SECTION"):
            elset = re.search(r"ELSET=([^,\s]+)", line).group(1)
            out[elset] = float(lines[i + 1].split(",")[0])
    return out


def test_inp_reads_back_with_meshio(panel, tmp_path):
    meshio = pytest.importorskip("meshio")
    path = tmp_path / "panel.inp"
    summary = exports.export(panel, path)
    assert summary["format"] == "inp"
    mesh = meshio.read(str(path), file_format="abaqus")
    np.testing.assert_allclose(mesh.points, panel.nodes, atol=1e-9)
    counts = {block.type: len(block.data) for block in mesh.cells}
    assert counts == {"quad": len(panel.quads), "triangle": len(panel.triangles),
                      "line": len(panel.beams)}
    blocks = {block.type: block.data for block in mesh.cells}
    np.testing.assert_array_equal(blocks["quad"], panel.quads)
    np.testing.assert_array_equal(blocks["triangle"], panel.triangles)
    assert set(np.unique(blocks["line"])) <= set(np.unique(np.concatenate(
        [blocks["quad"].ravel(), blocks["triangle"].ravel()])))
    # one elset per plate and per rod
    for k, pid in enumerate(panel.plate_ids):
        members = sum(len(a) for a in mesh.cell_sets["P_" + pid])
        expected = np.count_nonzero(panel.quad_plate == k) + np.count_nonzero(
            panel.triangle_plate == k)
        assert members == expected
    assert sum(len(a) for a in mesh.cell_sets["R_stiffener0"]) == len(panel.beams)
    # thickness per element through the shell sections' element sets
    sections = _shell_sections(path.read_text())
    assert sorted(sections.values()) == [8.0, 10.0]
    got = {}
    types = [block.type for block in mesh.cells]
    for elset, thickness in sections.items():
        for block_type, members in zip(types, mesh.cell_sets[elset]):
            for i in np.asarray(members).tolist():
                assert (block_type, i) not in got
                got[(block_type, i)] = thickness
    per_element = np.array([got[(t, i)] for t in ("quad", "triangle")
                            for i in range(len(blocks[t]))])
    assert len(got) == panel.n_shells
    # quads first, then triangles: the module's shell order
    np.testing.assert_allclose(per_element, expected_thickness(panel))


def test_inp_beam_sections_and_material(panel, tmp_path):
    path = tmp_path / "panel.inp"
    exports.write_inp(panel, path)
    text = path.read_text()
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("*BEAM SECTION"))
    assert "ELSET=R_stiffener0" in lines[i] and "SECTION=RECT" in lines[i]
    height, width = (float(v) for v in lines[i + 1].split(","))
    assert (height, width) == pytest.approx(exports.DEFAULT_FLAT_BAR)
    direction = np.array([float(v) for v in lines[i + 2].split(",")])
    # the stiffener lies along x on the deck and the web: the 1-direction is a plate normal
    assert abs(direction[0]) < 1e-9 and np.linalg.norm(direction) == pytest.approx(1.0)
    assert "*MATERIAL, NAME=STEEL\n*ELASTIC\n206000, 0.3\n*DENSITY\n7.85e-09" in text
    exports.write_inp(panel, path, dialect="abaqus")
    text = path.read_text()
    assert "*BEAM GENERAL SECTION, ELSET=R_stiffener0, SECTION=GENERAL" in text
    with pytest.raises(ValueError):
        exports.write_inp(panel, path, dialect="nastran")
    summary = exports.write_inp(panel, path, default_section=exports.flat_bar(150.0, 12.0))
    assert summary["default_section_rods"] == ["stiffener0"]
    text = path.read_text()
    assert "default section FB150x12" in text
    assert "SECTION=RECT\n150, 12\n" in text
    with pytest.raises(ValueError):
        exports.write_inp(panel, path, default_section={"area": 100.0})


# ----------------------------------------------------------------------------------------------
# Gmsh .msh and .unv


@pytest.mark.parametrize("ext", ["msh", "unv"])
def test_gmsh_formats_read_back(panel, tmp_path, ext):
    path = tmp_path / ("panel." + ext)
    summary = exports.export(panel, path)
    assert summary["format"] == ext and summary["orphan_nodes"] == 0
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        groups = {gmsh.model.getPhysicalName(d, t): (d, t)
                  for d, t in gmsh.model.getPhysicalGroups()}
        assert set(groups) == {"P_plate0", "P_plate1", "P_plate2", "R_stiffener0"}
        node_tags, coords, _ = gmsh.model.mesh.getNodes()
        assert len(node_tags) == len(panel.nodes)
        order = np.argsort(node_tags)
        np.testing.assert_allclose(coords.reshape(-1, 3)[order], panel.nodes, atol=1e-9)
        quad_tags, quad_nodes = gmsh.model.mesh.getElementsByType(3)
        tri_tags, _ = gmsh.model.mesh.getElementsByType(2)
        line_tags, line_nodes = gmsh.model.mesh.getElementsByType(1)
        assert len(quad_tags) == len(panel.quads)
        assert len(tri_tags) == len(panel.triangles)
        assert len(line_tags) == len(panel.beams)
        # the module's numbering: quads 1..Q, triangles next, beams after the shells
        np.testing.assert_array_equal(np.sort(quad_tags), np.arange(1, len(panel.quads) + 1))
        assert np.sort(line_tags)[0] == panel.n_shells + 1
        quad_conn = quad_nodes.reshape(-1, 4)[np.argsort(quad_tags)] - 1
        np.testing.assert_array_equal(quad_conn, panel.quads)
        assert set(line_nodes.tolist()) <= set(quad_nodes.tolist()) | set(
            gmsh.model.mesh.getElementsByType(2)[1].tolist())
        for k, pid in enumerate(panel.plate_ids):
            d, t = groups["P_" + pid]
            count = 0
            for entity in gmsh.model.getEntitiesForPhysicalGroup(d, t):
                count += sum(len(tags) for tags in gmsh.model.mesh.getElements(d, entity)[1])
            assert count == np.count_nonzero(panel.quad_plate == k) + np.count_nonzero(
                panel.triangle_plate == k)
    finally:
        gmsh.finalize()


@pytest.mark.parametrize("ext", ["msh", "unv"])
def test_gmsh_writer_leaves_an_open_session_alone(panel, tmp_path, ext):
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("mine")
        gmsh.model.occ.addBox(0, 0, 0, 1, 1, 1)
        gmsh.model.occ.synchronize()
        exports.write_gmsh(panel, tmp_path / ("panel." + ext))
        assert gmsh.model.getCurrent() == "mine"
        assert len(gmsh.model.getEntities(3)) == 1
        assert gmsh.option.getNumber("General.Terminal") == 0
    finally:
        gmsh.finalize()


def awkward_mesh():
    """Every case the .msh node and group rules have to get right: a plate with quads and
    triangles, plates and rods with no elements (between used ones), a pillar rod on nodes no
    plate uses, a rod on nodes only a later plate uses, an orphan node, shells interleaved
    across plates, coordinates of very different magnitudes with -0.0 and 1/3."""
    rng = np.random.default_rng(7)
    n = 40
    nodes = rng.normal(size=(n, 3)) * rng.choice([1e-3, 1.0, 1e3, 1e7], size=(n, 3))
    nodes[0] = [-0.0, 0.0, 1e-300]
    nodes[1] = [0.1, 1.0 / 3.0, -2.5e-17]
    quads = rng.integers(0, 30, size=(24, 4))
    triangles = rng.integers(0, 30, size=(12, 3))
    triangles[0] = [30, 31, 32]  # nodes only plate 4 uses
    beams = np.array([[36, 37], [37, 38], [30, 31], [2, 3], [31, 32]])  # 36-38: a pillar
    quad_plate = np.tile([0, 2, 3, 2, 6, 0], 4)
    triangle_plate = np.array([4, 2, 6, 2, 4, 6, 2, 2, 4, 6, 6, 2])
    beam_rod = np.array([3, 3, 1, 4, 1])  # node 39: in no element
    n_plates, n_rods = 7, 5
    return ShellMesh(nodes=nodes, quads=quads, triangles=triangles, beams=beams,
                     quad_plate=quad_plate, triangle_plate=triangle_plate, beam_rod=beam_rod,
                     plate_ids=["p{}".format(i) for i in range(n_plates)],
                     plate_kind=["plate"] * n_plates, plate_thickness=np.ones(n_plates),
                     rod_ids=["r-{}".format(i) for i in range(n_rods)],
                     rod_kind=["edge"] * n_rods)


def read_msh(path):
    """What gmsh.open reads from a file: nodes and elements by tag, physical groups with their
    names and entities, and the nodes and elements of every entity."""
    gmsh.initialize(readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(str(path))
        tags, coords, _ = gmsh.model.mesh.getNodes()
        order = np.argsort(tags)
        out = {"node_tags": tags[order], "coords": coords.reshape(-1, 3)[order], "elements": {},
               "groups": {}, "entities": {}}
        for gtype in (1, 2, 3):
            etags, conn = gmsh.model.mesh.getElementsByType(gtype)
            order = np.argsort(etags)
            out["elements"][gtype] = (etags[order], conn.reshape(len(etags), -1)[order])
        for dim, tag in gmsh.model.getPhysicalGroups():
            out["groups"][dim, tag] = (gmsh.model.getPhysicalName(dim, tag), sorted(
                gmsh.model.getEntitiesForPhysicalGroup(dim, tag).tolist()))
        for dim, tag in gmsh.model.getEntities():
            node_tags = gmsh.model.mesh.getNodes(dim, tag)[0]
            types, etags, _ = gmsh.model.mesh.getElements(dim, tag)
            out["entities"][dim, tag] = (node_tags.tolist(), {
                int(t): e.tolist() for t, e in zip(types, etags)})
        return out
    finally:
        gmsh.finalize()


def assert_same_msh(a, b):
    np.testing.assert_array_equal(a["node_tags"], b["node_tags"])
    np.testing.assert_array_equal(a["coords"], b["coords"])
    assert a["elements"].keys() == b["elements"].keys()
    for gtype in a["elements"]:
        np.testing.assert_array_equal(a["elements"][gtype][0], b["elements"][gtype][0])
        np.testing.assert_array_equal(a["elements"][gtype][1], b["elements"][gtype][1])
    assert a["groups"] == b["groups"]
    assert a["entities"] == b["entities"]


@pytest.mark.parametrize("which", ["panel", "awkward"])
def test_msh_reads_back_as_gmsh_writes_it(panel, tmp_path, which):
    """The direct .msh writer against Gmsh's writer of the discrete model (the old path, still
    what writes .unv), through gmsh.open; then against the arrays themselves."""
    mesh = panel if which == "panel" else awkward_mesh()
    exports._write_through_gmsh(mesh, tmp_path / "gmsh.msh")
    summary = exports.write_gmsh(mesh, tmp_path / "direct.msh")
    ours = read_msh(tmp_path / "direct.msh")
    assert_same_msh(ours, read_msh(tmp_path / "gmsh.msh"))

    used = np.unique(np.concatenate([mesh.quads.ravel(), mesh.triangles.ravel(),
                                     mesh.beams.ravel()]))
    assert summary["orphan_nodes"] == len(mesh.nodes) - len(used)
    np.testing.assert_array_equal(ours["node_tags"], used + 1)
    np.testing.assert_allclose(ours["coords"], mesh.nodes[used], rtol=1e-15, atol=1e-300)
    n_quads, n_shells = len(mesh.quads), mesh.n_shells
    for gtype, ids, conn in ((3, np.arange(1, n_quads + 1), mesh.quads),
                             (2, np.arange(n_quads + 1, n_shells + 1), mesh.triangles),
                             (1, np.arange(n_shells + 1, n_shells + len(mesh.beams) + 1),
                              mesh.beams)):
        np.testing.assert_array_equal(ours["elements"][gtype][0], ids)
        np.testing.assert_array_equal(ours["elements"][gtype][1], conn + 1)
    # a group per plate and per rod with elements, tags plates 1..P then rods P+1..P+R
    n_plates = len(mesh.plate_ids)
    plates = np.unique(np.concatenate([mesh.quad_plate, mesh.triangle_plate]))
    rods = np.unique(mesh.beam_rod)
    expected = {(2, int(i) + 1): ("P_" + mesh.plate_ids[i], [int(i) + 1]) for i in plates}
    expected.update({(1, n_plates + int(i) + 1): (
        "R_" + mesh.rod_ids[i].replace("-", "_"), [int(i) + 1]) for i in rods})
    assert ours["groups"] == expected
    assert summary["plate_groups"] == len(plates) and summary["rod_groups"] == len(rods)
    # each entity holds its elements, and each node sits on the first plate using it, else on
    # the first rod
    owner = {}
    for dim, label, conn in ((2, mesh.quad_plate, mesh.quads),
                             (2, mesh.triangle_plate, mesh.triangles),
                             (1, mesh.beam_rod, mesh.beams)):
        for k, row in zip(label.tolist(), conn.tolist()):
            for node in row:
                owner[node] = min(owner.get(node, (3, 0)), (-dim, k))
    assert set(ours["entities"]) == {(2, int(i) + 1) for i in plates} | {
        (1, int(i) + 1) for i in rods}
    for (dim, tag), (node_tags, elements) in ours["entities"].items():
        assert node_tags == sorted(n + 1 for n, o in owner.items() if o == (-dim, tag - 1))
        if dim == 2:
            quads = np.flatnonzero(mesh.quad_plate == tag - 1) + 1
            tris = np.flatnonzero(mesh.triangle_plate == tag - 1) + n_quads + 1
            assert elements == {t: ids.tolist() for t, ids in ((3, quads), (2, tris))
                                if len(ids)}
        else:
            assert elements == {1: (np.flatnonzero(mesh.beam_rod == tag - 1)
                                    + n_shells + 1).tolist()}


@pytest.mark.skipif(not gmsh.__version__.startswith("4.15."),
                    reason="the byte layout is that of Gmsh 4.15's writer")
def test_msh_is_byte_for_byte_what_gmsh_writes(panel, tmp_path):
    """Down to the entity bounding boxes and the block order (Gmsh 4.15.2 measured)."""
    empty = dataclasses.replace(panel, quads=np.zeros((0, 4)), triangles=np.zeros((0, 3)),
                                beams=np.zeros((0, 2)), quad_plate=[], triangle_plate=[],
                                beam_rod=[])
    for k, mesh in enumerate([panel, awkward_mesh(), empty]):
        exports._write_through_gmsh(mesh, tmp_path / "gmsh{}.msh".format(k))
        exports.write_gmsh(mesh, tmp_path / "direct{}.msh".format(k))
        assert (tmp_path / "direct{}.msh".format(k)).read_bytes() == (
            tmp_path / "gmsh{}.msh".format(k)).read_bytes(), k


def test_msh_reads_back_with_meshio(tmp_path):
    meshio = pytest.importorskip("meshio")
    mesh = awkward_mesh()
    path = tmp_path / "mesh.msh"
    exports.write_gmsh(mesh, path)
    read = meshio.read(str(path))
    counts = {}
    for block in read.cells:
        counts[block.type] = counts.get(block.type, 0) + len(block.data)
    assert counts == {"quad": len(mesh.quads), "triangle": len(mesh.triangles),
                      "line": len(mesh.beams)}
    used = np.unique(np.concatenate([mesh.quads.ravel(), mesh.triangles.ravel(),
                                     mesh.beams.ravel()]))
    assert 39 not in used and len(read.points) == len(used)
    # meshio numbers points in file order: compare the corners of every cell, blocks in plate
    # (rod) order, cells ascending within one
    for kind, conn, label in (("quad", mesh.quads, mesh.quad_plate),
                              ("triangle", mesh.triangles, mesh.triangle_plate),
                              ("line", mesh.beams, mesh.beam_rod)):
        cells = np.concatenate([b.data for b in read.cells if b.type == kind])
        expected = mesh.nodes[conn[np.argsort(label, kind="stable")]]
        np.testing.assert_allclose(read.points[cells], expected, rtol=1e-15, atol=1e-300)
    names = {name: tuple(int(v) for v in value) for name, value in read.field_data.items()}
    assert names == {"P_p0": (1, 2), "P_p2": (3, 2), "P_p3": (4, 2), "P_p4": (5, 2),
                     "P_p6": (7, 2), "R_r_1": (9, 1), "R_r_3": (11, 1), "R_r_4": (12, 1)}
    physical = np.concatenate(read.cell_data["gmsh:physical"])
    assert sorted(physical.tolist()) == sorted(
        (mesh.quad_plate + 1).tolist() + (mesh.triangle_plate + 1).tolist()
        + (mesh.beam_rod + len(mesh.plate_ids) + 1).tolist())


def test_msh_leaves_the_mesh_and_nastran_alone(panel, tmp_path):
    """Writing .msh changes nothing the other writers see: the Nastran deck written after it is
    the one written before, and pyNastran reads it."""
    bdf_mod = pytest.importorskip("pyNastran.bdf.bdf")
    before = {k: np.array(v, copy=True) for k, v in vars(panel).items()
              if isinstance(v, np.ndarray)}
    exports.write_nastran(panel, tmp_path / "before.bdf")
    exports.write_gmsh(panel, tmp_path / "panel.msh")
    exports.write_nastran(panel, tmp_path / "after.bdf")
    for key, value in before.items():
        np.testing.assert_array_equal(getattr(panel, key), value)
    assert (tmp_path / "after.bdf").read_bytes() == (tmp_path / "before.bdf").read_bytes()
    model = bdf_mod.BDF(debug=None)
    model.read_bdf(str(tmp_path / "after.bdf"), xref=True, punch=True)
    assert model.card_count["CQUAD4"] == len(panel.quads)
    assert model.card_count["CTRIA3"] == len(panel.triangles)
    assert model.card_count["CBAR"] == len(panel.beams)


def test_export_dispatch(panel, tmp_path):
    with pytest.raises(ValueError):
        exports.export(panel, tmp_path / "mesh.stl")
    summary = exports.export(panel, tmp_path / "deck.dat", format="nas")
    assert summary["format"] == "nastran" and (tmp_path / "deck.dat").exists()
    for key in ("nodes", "quads", "triangles", "beams", "seconds", "default_thickness_plates"):
        assert key in summary
    assert summary["quads"] == len(panel.quads)


def test_large_mesh_writes_fast(tmp_path):
    n = 200  # 40,000 quads, 8,000 beams
    xs = np.linspace(0.0, 20000.0, n + 1)
    x, y = np.meshgrid(xs, xs)
    nodes = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.column_stack([idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(),
                             idx[1:, :-1].ravel()])
    beams = np.concatenate([np.column_stack([idx[r, :-1], idx[r, 1:]]) for r in range(5, n, 5)])
    plate = (np.arange(len(quads)) // n) // 20
    rod = np.repeat(np.arange(len(beams) // n), n)
    mesh = ShellMesh(nodes=nodes, quads=quads, triangles=[], beams=beams, quad_plate=plate,
                     triangle_plate=[], beam_rod=rod, plate_ids=[str(i) for i in range(10)],
                     plate_kind=["plate"] * 10, plate_thickness=np.arange(10) + 8.0,
                     rod_ids=[str(i) for i in range(rod.max() + 1)],
                     rod_kind=["stiffener"] * (rod.max() + 1))
    for ext, limit in (("bdf", 10.0), ("inp", 10.0), ("msh", 10.0)):
        summary = exports.export(mesh, tmp_path / ("big." + ext))
        assert summary["seconds"] < limit, summary


# ----------------------------------------------------------------------------------------------
# CalculiX


def plate_theory_deflection(a=A, t=T, q=Q):
    """Clamped square plate under uniform pressure (Timoshenko): w = 0.00126 q a^4 / D."""
    d = E * t**3 / (12.0 * (1.0 - NU**2))
    return 0.00126 * q * a**4 / d


def clamped_edges(mesh):
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    tol = 1e-6 * A
    return np.flatnonzero((x < tol) | (x > A - tol) | (y < tol) | (y > A - tol))


def run_ccx(mesh, workdir, pressure=Q, **options):
    """Solve the clamped plate with CalculiX; the (N, 3) displacements from the .dat file."""
    if shutil.which("ccx") is None:
        pytest.skip("CalculiX (ccx) not found on PATH")
    step = exports.LinearStep(fixed_nodes=clamped_edges(mesh), pressure=pressure)
    exports.write_inp(mesh, workdir / "job.inp", step=step, **options)
    run = subprocess.run(["ccx", "-i", "job"], cwd=str(workdir), capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert "*ERROR" not in run.stdout, run.stdout[-2000:]
    return read_dat_displacements(workdir / "job.dat", len(mesh.nodes))


def read_dat_displacements(path, n_nodes):
    values = np.full((n_nodes, 3), np.nan)
    row = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$")
    in_block = False
    for line in path.read_text().splitlines():
        if "displacements" in line:
            in_block = True
            continue
        match = row.match(line) if in_block else None
        if match:
            node = int(match.group(1))
            if node <= n_nodes:
                values[node - 1] = [float(v) for v in match.groups()[1:]]
    assert np.isfinite(values).all(), "displacements missing from the .dat file"
    return values


def test_calculix_clamped_plate_matches_plate_theory(tmp_path):
    mesh = square_plate(n=20)
    u = run_ccx(mesh, tmp_path)
    w_max = float(np.max(np.abs(u[:, 2])))
    w_theory = plate_theory_deflection()
    assert w_max == pytest.approx(w_theory, rel=0.05), (w_max, w_theory)
    # positive P moves the shell along its element normal (+z here: counter-clockwise quads)
    assert u[:, 2].max() == pytest.approx(w_max)
    centre = np.argmin(np.linalg.norm(mesh.nodes - [A / 2, A / 2, 0.0], axis=1))
    assert abs(u[centre, 2]) == pytest.approx(w_max, rel=1e-6)


def test_calculix_stiffened_plate_deflects_less(tmp_path):
    bare = square_plate(n=20)
    one = square_plate(n=20, stiffeners=1)
    two = square_plate(n=21, stiffeners=2)
    assert len(one.beams) == 20 and len(two.beams) == 42
    shell_nodes = set(np.unique(one.quads).tolist())
    assert set(np.unique(one.beams).tolist()) <= shell_nodes
    (tmp_path / "bare").mkdir()
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    w_bare = np.abs(run_ccx(bare, tmp_path / "bare")[:, 2]).max()
    u_one = run_ccx(one, tmp_path / "one")
    w_one = np.abs(u_one[:, 2]).max()
    w_two = np.abs(run_ccx(two, tmp_path / "two")[:, 2]).max()
    assert w_one < 0.5 * w_bare, (w_one, w_bare)
    assert w_two < w_bare, (w_two, w_bare)
    # the stiffener line barely moves compared with the middle of the panels beside it
    on_line = np.unique(one.beams)
    assert np.abs(u_one[on_line, 2]).max() < w_one


def test_calculix_runs_the_mixed_panel(panel, tmp_path):
    """Quads, triangles, a T-junction and a stiffener on it, pressure on the deck plates."""
    if shutil.which("ccx") is None:
        pytest.skip("CalculiX (ccx) not found on PATH")
    x, y, z = panel.nodes.T
    tol = 1e-6 * A
    fixed = np.flatnonzero((np.abs(z) < tol) & ((x < tol) | (x > A - tol) | (y < tol)
                                                | (y > A - tol)) | (z < -200.0 + tol))
    centre = int(np.argmin(np.linalg.norm(panel.nodes - [A / 2, A / 4, 0.0], axis=1)))
    mesh = dataclasses.replace(panel, response_nodes={"centre P1": centre})
    step = exports.LinearStep(fixed_nodes=fixed, pressure=Q, pressure_plates=["plate0", "plate1"])
    exports.write_inp(mesh, tmp_path / "job.inp", step=step)
    text = (tmp_path / "job.inp").read_text()
    assert "*NSET, NSET=RP_centre_P1\n{}\n".format(centre + 1) in text
    assert "P_plate0, P, 0.01\nP_plate1, P, 0.01\n" in text
    run = subprocess.run(["ccx", "-i", "job"], cwd=str(tmp_path), capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0 and "*ERROR" not in run.stdout, run.stdout[-2000:]
    u = read_dat_displacements(tmp_path / "job.dat", len(mesh.nodes))
    assert np.abs(u[:, 2]).max() > 0.0
    # the plate centre between clamped edge and stiffened junction moves most of the deck side
    deck = np.abs(z) < tol
    assert abs(u[centre, 2]) > 0.5 * np.abs(u[deck, 2]).max()


def test_solver_model_rejects_a_bad_mesh(panel):
    bad = dataclasses.replace(panel, plate_thickness=np.array([10.0]))
    with pytest.raises(ValueError):
        exports.solver_model(bad)
