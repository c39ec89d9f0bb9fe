"""A ShellMesh as a FreeCAD FEM analysis: the FemMesh, the thickness assignment FreeCAD's
CalculiX writer will make, and CalculiX run headless through femtools.ccxtools.FemToolsCcx."""

import os
import shutil
import sys
import tempfile

import numpy as np
import pytest

from freecad_shipmesh.freecad_path import ensure_freecad

ensure_freecad()

import FreeCAD  # noqa: E402

from freecad_shipmesh.app import fem_export  # noqa: E402
from freecad_shipmesh.core import exports  # noqa: E402
from freecad_shipmesh.core.mesh import ShellMesh  # noqa: E402

A = 1000.0
Q = 0.01


def grid_plate(n=20, thickness=(10.0,), stiffener=False, a=A):
    """An a x a plate of n x n quads (counter-clockwise about +z), split along y = a/2 into
    two plates when two thicknesses are given; with a stiffener on that line."""
    xs = np.linspace(0.0, a, n + 1)
    x, y = np.meshgrid(xs, xs)
    nodes = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.column_stack([idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(),
                             idx[1:, :-1].ravel()])
    row = np.arange(len(quads)) // n
    plates = len(thickness)
    quad_plate = (row >= n // 2).astype(np.int64) if plates == 2 else np.zeros(len(quads))
    beams = np.column_stack([idx[n // 2, :-1], idx[n // 2, 1:]]) if stiffener else []
    return ShellMesh(
        nodes=nodes, quads=quads, triangles=[], beams=beams, quad_plate=quad_plate,
        triangle_plate=[], beam_rod=np.zeros(n if stiffener else 0),
        plate_ids=["P{}".format(k) for k in range(plates)], plate_kind=["plate"] * plates,
        plate_thickness=list(thickness), rod_ids=["S"] if stiffener else [],
        rod_kind=["stiffener"] if stiffener else [])


def edge_nodes(mesh, a=A):
    x, y = mesh.nodes[:, 0], mesh.nodes[:, 1]
    tol = 1e-6 * a
    return np.flatnonzero((x < tol) | (x > a - tol) | (y < tol) | (y > a - tol))


def plate_theory_deflection(t=10.0, a=A, q=Q):
    e, nu = exports.STEEL.youngs, exports.STEEL.poisson
    return 0.00126 * q * a**4 / (e * t**3 / (12.0 * (1.0 - nu**2)))


@pytest.fixture
def document():
    doc = FreeCAD.newDocument("ShipMeshFemTest")
    yield doc
    FreeCAD.closeDocument(doc.Name)


@pytest.fixture(scope="module")
def ccxtools():
    """femtools.ccxtools (it imports PySide: FreeCAD's shim in Ext), and a ccx on PATH."""
    if shutil.which("ccx") is None:
        pytest.skip("CalculiX (ccx) not found on PATH")
    fem_export._import_objects_fem()
    ext = os.path.join(FreeCAD.getResourceDir(), "Ext")
    if os.path.isdir(ext) and ext not in sys.path:
        sys.path.append(ext)
    try:
        from femtools import ccxtools as module
    except ImportError as error:
        pytest.skip("femtools.ccxtools cannot be imported headless: {}".format(error))
    return module


def solve(ccxtools, export):
    """Write, run and read back through FreeCAD's own CalculiX tools; the result object and
    the input file FreeCAD wrote."""
    fea = ccxtools.FemToolsCcx(export.analysis, export.solver)
    fea.update_objects()
    fea.setup_working_dir(tempfile.mkdtemp(prefix="shipmesh_ccx_"))
    fea.setup_ccx()
    message = fea.check_prerequisites()
    assert message == "", message
    fea.write_inp_file()
    assert fea.inp_file_name
    assert fea.ccx_run() == 0
    fea.load_results()
    results = [o for o in export.analysis.Group if o.isDerivedFrom("Fem::FemResultObject")]
    assert results, "no result object loaded"
    with open(fea.inp_file_name) as f:
        text = f.read()
    shutil.rmtree(fea.working_dir, ignore_errors=True)
    return results[0], text


def test_femmesh_keeps_ids_and_groups():
    mesh = grid_plate(n=6, thickness=(10.0, 12.0), stiffener=True)
    femmesh = fem_export.femmesh_from_shellmesh(mesh)
    assert femmesh.NodeCount == len(mesh.nodes)
    assert femmesh.FaceCount == len(mesh.quads)
    assert femmesh.EdgeCount == len(mesh.beams)
    for i in (0, 17, len(mesh.quads) - 1):
        assert list(femmesh.getElementNodes(i + 1)) == (mesh.quads[i] + 1).tolist()
    first_beam = len(mesh.quads) + 1
    assert list(femmesh.getElementNodes(first_beam)) == (mesh.beams[0] + 1).tolist()
    node = femmesh.Nodes[8]
    assert (node.x, node.y, node.z) == pytest.approx(tuple(mesh.nodes[7]))
    groups = {femmesh.getGroupName(g): g for g in femmesh.Groups}
    assert set(groups) == {"P_P0", "P_P1", "R_S"}
    assert femmesh.getGroupElementType(groups["P_P1"]) == "Face"
    assert sorted(femmesh.getGroupElements(groups["P_P1"])) == (
        np.flatnonzero(mesh.quad_plate == 1) + 1).tolist()
    assert len(femmesh.getGroupElements(groups["R_S"])) == len(mesh.beams)


def test_plate_faces_follow_the_mesh_boundary():
    mesh = grid_plate(n=8, thickness=(10.0, 12.0))
    # an opening: drop the 2 x 2 quads in the middle of plate P0
    keep = np.ones(len(mesh.quads), dtype=bool)
    keep[[8 * 1 + 3, 8 * 1 + 4, 8 * 2 + 3, 8 * 2 + 4]] = False
    mesh.quads, mesh.quad_plate = mesh.quads[keep], mesh.quad_plate[keep]
    faces, _, failed, warped = fem_export.plate_faces(mesh)
    assert failed == [] and warped == []
    assert faces[0].Area == pytest.approx(A * A / 2 - 4 * (A / 8) ** 2)
    assert faces[1].Area == pytest.approx(A * A / 2)
    assert len(faces[1].Edges) == 4  # collinear boundary nodes dropped
    assert len(faces[0].Wires) == 2  # outline and opening


def test_warped_plate_gets_its_bilinear_patch():
    mesh = grid_plate(n=6)
    u, v = mesh.nodes[:, 0] / A, mesh.nodes[:, 1] / A
    mesh.nodes[:, 2] = 100.0 * u * v  # the bilinear patch through a lifted corner
    faces, _, failed, warped = fem_export.plate_faces(mesh)
    assert failed == [] and warped == [0]
    femmesh = fem_export.femmesh_from_shellmesh(mesh)
    assert len(femmesh.getNodesByFace(faces[0])) == len(mesh.nodes)


def test_analysis_objects(document):
    mesh = grid_plate(n=10, thickness=(10.0, float("nan")), stiffener=True)
    export = fem_export.make_analysis(mesh, doc=document)
    members = export.analysis.Group
    assert export.mesh_object in members and export.material in members
    assert export.solver in members
    thickness = sorted(o.Thickness.getValueAs("mm").Value for o in export.shell_thicknesses)
    # the second plate had none: the documented default, the same value as the first
    assert thickness == [exports.DEFAULT_THICKNESS]
    assert export.summary["default_thickness_plates"] == ["P1"]
    assert export.material.Material["YoungsModulus"].startswith("206000")
    assert export.plate_faces == {"P0": "Face1", "P1": "Face2"}
    assert export.rod_edges == {"S": "Edge1"}
    if not fem_export.fem_accepts_shells_with_beams():
        assert export.beam_sections == []
        assert any("refuses beam sections" in note for note in export.notes)


def test_two_thicknesses_are_assigned_by_face(document):
    mesh = grid_plate(n=10, thickness=(10.0, 14.0))
    mesh.quad_plate[:30] = 1  # make the 14 mm plate the smaller one: it gets References
    mesh.quad_plate[30:] = 0
    export = fem_export.make_analysis(mesh, doc=document)
    by_value = {o.Thickness.getValueAs("mm").Value: o for o in export.shell_thicknesses}
    assert by_value[10.0].References == []
    ((obj, names),) = by_value[14.0].References
    assert obj is export.plates_object and names == (export.plate_faces["P1"],)
    assert export.summary["thickness_check"] == {"missed": 0, "foreign": 0, "double": 0}


def test_fem_workbench_solves_the_clamped_plate(document, ccxtools):
    mesh = grid_plate(n=20)
    export = fem_export.make_analysis(mesh, doc=document)
    fixed = fem_export.add_fixed(export, edge_nodes(mesh))
    assert len(fixed.References[0][1]) == 4  # the plate face's four edges
    fem_export.add_pressure(export, Q)
    result, text = solve(ccxtools, export)
    w = max(result.DisplacementLengths)
    assert w == pytest.approx(plate_theory_deflection(), rel=0.05)
    assert "*SHELL SECTION" in text and "\n10\n" in text


def test_fem_workbench_two_thicknesses(document, ccxtools):
    mesh = grid_plate(n=20, thickness=(10.0, 12.0))
    export = fem_export.make_analysis(mesh, doc=document)
    fem_export.add_fixed(export, edge_nodes(mesh))
    fem_export.add_pressure(export, Q)
    result, text = solve(ccxtools, export)
    sections = text.count("*SHELL SECTION")
    assert sections == 2
    for value in ("\n10\n", "\n12\n"):
        assert value in text
    w = max(result.DisplacementLengths)
    # half the plate stiffer: between the two uniform plates
    assert plate_theory_deflection(12.0) < w < plate_theory_deflection(10.0)


def test_fem_workbench_pressure_on_some_plates(document, ccxtools):
    mesh = grid_plate(n=20, thickness=(10.0, 10.0))
    export = fem_export.make_analysis(mesh, doc=document)
    fem_export.add_fixed(export, edge_nodes(mesh))
    pressure = fem_export.add_pressure(export, Q, plate_ids=["P0"])
    assert pressure.References == [(export.plates_object, ("Face1",))]
    result, _ = solve(ccxtools, export)
    lengths = np.array(result.DisplacementLengths)
    loaded = mesh.nodes[:, 1] < A / 4
    assert lengths[loaded].max() > 2 * lengths[mesh.nodes[:, 1] > 3 * A / 4].max()
    assert lengths.max() < plate_theory_deflection()


def test_fem_workbench_beams_only(document, ccxtools):
    n, length = 10, 1000.0
    nodes = np.column_stack([np.linspace(0.0, length, n + 1), np.zeros(n + 1), np.zeros(n + 1)])
    beams = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    mesh = ShellMesh(nodes=nodes, quads=[], triangles=[], beams=beams, quad_plate=[],
                     triangle_plate=[], beam_rod=np.zeros(n), plate_ids=[], plate_kind=[],
                     plate_thickness=[], rod_ids=["B"], rod_kind=["stiffener"])
    export = fem_export.make_analysis(mesh, doc=document)
    (section,) = export.beam_sections
    assert section.SectionType == "Rectangular"
    assert section.RectHeight.getValueAs("mm").Value == pytest.approx(200.0)
    assert section.RectWidth.getValueAs("mm").Value == pytest.approx(10.0)
    fem_export.add_fixed(export, [0])
    objects_fem = fem_export._import_objects_fem()
    force = objects_fem.makeConstraintForce(document, "Pull")
    force.References = [(export.rods_object, ("Vertex2",))]
    force.Force = 1000.0
    force.Direction = (export.rods_object, ["Edge1"])
    export.analysis.addObject(force)
    document.recompute()
    result, text = solve(ccxtools, export)
    assert "*BEAM SECTION" in text and "SECTION=RECT" in text
    axial = 1000.0 * length / (exports.STEEL.youngs * exports.DEFAULT_SECTION["area"])
    assert max(result.DisplacementLengths) == pytest.approx(axial, rel=0.02)


def test_shell_and_beam_sections_refused_by_this_freecad(document, ccxtools):
    if fem_export.fem_accepts_shells_with_beams():
        pytest.skip("this FreeCAD accepts beam sections next to shell thicknesses")
    mesh = grid_plate(n=10, stiffener=True)
    export = fem_export.make_analysis(mesh, doc=document, beam_sections=True)
    assert export.beam_sections
    fem_export.add_fixed(export, edge_nodes(mesh))
    fea = ccxtools.FemToolsCcx(export.analysis, export.solver)
    fea.update_objects()
    assert "Beam sections and shell thicknesses" in fea.check_prerequisites()


def test_reference_g1_through_the_pipeline(document, tmp_path):
    """G1 meshed by the project's pipeline (skipped when it is not usable here): every export
    and the FEM analysis carry it, and FreeCAD's face search would give each element its
    plate's thickness."""
    import conftest

    path = conftest.reference_path("G1")
    try:
        from freecad_shipmesh.app import pipeline
        from freecad_shipmesh.core import formats
        from freecad_shipmesh.core.options import MeshOptions

        dictionary = formats.load(str(path))
        with open(os.devnull, "w") as quiet:
            mesh, _, _ = pipeline.mesh_dictionary(dictionary, MeshOptions(processes=1),
                                                  progress=pipeline.Progress(stream=quiet))
    except (ImportError, AttributeError, TypeError) as error:
        pytest.skip("the pipeline cannot mesh G1 here: {}".format(error))
    bdf = pytest.importorskip("pyNastran.bdf.bdf")
    summary = exports.export(mesh, tmp_path / "g1.bdf", dictionary=dictionary)
    model = bdf.BDF(debug=None)
    model.read_bdf(str(tmp_path / "g1.bdf"), xref=True, punch=True)
    assert model.card_count["CQUAD4"] == len(mesh.quads)
    assert model.card_count.get("CTRIA3", 0) == len(mesh.triangles)
    assert model.card_count.get("CBAR", 0) == len(mesh.beams)
    thickness = {p.id: p.thickness for p in dictionary.plates.values()}
    for k in range(0, len(mesh.quads), 97):
        expected = thickness.get(mesh.plate_ids[mesh.quad_plate[k]]) or exports.DEFAULT_THICKNESS
        assert model.elements[k + 1].pid_ref.t == pytest.approx(expected)
    assert set(summary["default_thickness_plates"]) == {
        mesh.plate_ids[i] for i in set(mesh.quad_plate.tolist()) | set(
            mesh.triangle_plate.tolist()) if not thickness.get(mesh.plate_ids[i])}
    export = fem_export.make_analysis(mesh, doc=document, dictionary=dictionary)
    assert export.summary["failed_faces"] == []
    assert export.summary["thickness_check"] == {"missed": 0, "foreign": 0, "double": 0}
    assert export.mesh_object.FemMesh.FaceCount == mesh.n_shells
