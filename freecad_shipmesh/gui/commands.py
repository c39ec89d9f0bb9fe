"""The workbench's commands, on a small base class in the manner of FEM's CommandManager.

Each command declares its resources and when it is active ("always", "with_document",
"with_result", "with_selection"); Activated does the work. register() adds them to FreeCADGui
once; TOOLBAR and MENU list them for InitGui.
"""

import os

import FreeCAD
import FreeCADGui

from ..app import result as app_result
from . import resources
from .qt import QtCore
from .qt import QtWidgets

EXPORT_FILTERS = (
    # filter, core.exports format name
    ("Nastran bulk data (*.bdf *.nas *.dat)", "bdf"),
    ("Abaqus / CalculiX input (*.inp)", "inp"),
    ("Gmsh mesh (*.msh)", "msh"),
    ("I-deas universal (*.unv)", "unv"),
)


def _main_window():
    return FreeCADGui.getMainWindow()


def _warn(text):
    FreeCAD.Console.PrintWarning("ShipMesh: {}\n".format(text))


class Command:
    """Base class: resources from class attributes, activity from ``is_active``."""

    name = ""
    pixmap = ""
    menutext = ""
    tooltip = ""
    accel = ""
    is_active = "with_document"

    def GetResources(self):
        return {
            "Pixmap": resources.icon(self.pixmap or self.name),
            "MenuText": QtCore.QT_TRANSLATE_NOOP(self.name, self.menutext),
            "ToolTip": QtCore.QT_TRANSLATE_NOOP(self.name, self.tooltip),
            "Accel": self.accel,
        }

    def IsActive(self):
        if self.is_active == "always":
            return True
        if FreeCAD.ActiveDocument is None:
            return False
        if self.is_active == "with_result":
            return selected_result() is not None
        if self.is_active == "with_selection":
            return bool(FreeCADGui.Selection.getSelection())
        return True

    def Activated(self):
        raise NotImplementedError


def selected_result():
    """The selected result, else the only (or newest) result of the active document."""
    from . import defects

    return defects.current_result()


class MeshForClass(Command):
    name = "ShipMesh_MeshForClass"
    menutext = "Mesh for class"
    tooltip = ("Mesh the selection (or the whole document) into a class-compliant quad shell "
               "mesh, in a separate process, with live progress")
    accel = "S, M"

    def Activated(self):
        from . import task_mesh

        doc = FreeCAD.ActiveDocument
        target = None
        selection = FreeCADGui.Selection.getSelection()
        if len(selection) == 1 and app_result.is_result(selection[0]):
            target = selection[0]
        return task_mesh.open_panel(doc, None, target)


DEGENERATE_VIEW = 10.0  # a degenerate triangle is shown within this many times its size
DEGENERATE_MIN_VIEW = 200.0  # mm: and at least this far round it


class HighlightDegenerate(Command):
    name = "ShipMesh_HighlightDegenerate"
    menutext = "Highlight degenerate triangles"
    tooltip = ("Fade every element but the degenerate triangles (the signature of overlapping "
               "or unconnected plates) and zoom to the first; again for the next one, and "
               "after the last back to the whole mesh")
    is_active = "with_result"
    steps = {}  # result object name -> the degenerate triangle shown last

    def Activated(self):
        import numpy as np

        from .view_provider import zoom_to

        from . import defects

        obj = selected_result()
        defects.clear(obj)
        vobj = obj.ViewObject
        flags = app_result.classes(obj)
        bad = np.flatnonzero(flags.degenerate) if flags is not None else np.zeros(0, int)
        step = self.steps.get(obj.Name, -1) + 1 if vobj.HighlightDegenerate else 0
        if step >= max(len(bad), 1):  # past the last one: the whole mesh again
            vobj.HighlightDegenerate = False
            self.steps.pop(obj.Name, None)
            return
        vobj.HighlightDegenerate = True
        self.steps[obj.Name] = step
        if not len(bad):
            _warn("{} has no degenerate triangle".format(obj.Label))
            return
        box = app_result.element_bound_box(obj, bad[step:step + 1])
        zoom_to((box.Center.x, box.Center.y, box.Center.z),
                max(DEGENERATE_VIEW * box.DiagonalLength, DEGENERATE_MIN_VIEW))
        FreeCAD.Console.PrintMessage("ShipMesh: degenerate triangle {} of {} at ({:.0f}, {:.0f}, "
                                     "{:.0f})\n".format(step + 1, len(bad), box.Center.x,
                                                         box.Center.y, box.Center.z))


class NextDefect(Command):
    name = "ShipMesh_NextDefect"
    menutext = "Next defect"
    tooltip = "Zoom to the next cluster of bad elements (worst first) and select its plates"
    accel = "S, N"
    is_active = "with_result"

    def Activated(self):
        from . import defects
        from . import task_mesh

        panel = task_mesh.active_panel()
        if panel is not None and app_result.is_alive(panel.result):
            panel.next_defect()
            return
        obj = selected_result()
        defect = defects.show_next(obj)
        if defect is None:
            _warn("{} has no defect to show".format(obj.Label))
        else:
            FreeCAD.Console.PrintMessage("ShipMesh: {}\n".format(defects.describe(defect)))


class ImportDictionary(Command):
    name = "ShipMesh_ImportDictionary"
    menutext = "Import element dictionary..."
    tooltip = ("Build plates, stiffeners and response points as FreeCAD objects from an element "
               "dictionary (reference or native JSON)")
    is_active = "always"

    def Activated(self):
        path, _ = QtWidgets.QFileDialog.getOpenFileName(
            _main_window(), "Import element dictionary", "",
            "Element dictionary (*.json);;All files (*)")
        if path:
            return import_dictionary(path)
        return None


def import_dictionary(path, doc=None):
    """core.formats.load -> app.shapes.build_document; a bad file is reported, nothing built."""
    from ..app import shapes
    from ..core import formats
    from ..core.dictionary import DictionaryError

    try:
        dictionary = formats.load(path)
        doc = shapes.build_document(dictionary, doc=doc,
                                    name=os.path.splitext(os.path.basename(path))[0])
    except (DictionaryError, OSError) as exc:
        QtWidgets.QMessageBox.warning(_main_window(), "ShipMesh",
                                      "Cannot import {}:\n{}".format(path, exc))
        return None
    if FreeCADGui.ActiveDocument is not None:
        FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
        FreeCADGui.SendMsgToActiveView("ViewFit")
    return doc


class Export(Command):
    name = "ShipMesh_Export"
    menutext = "Export mesh..."
    tooltip = "Write the selected mesh result for a solver: Nastran, Abaqus/CalculiX, Gmsh, UNV"
    is_active = "with_result"

    def Activated(self):
        obj = selected_result()
        filters = ";;".join(f for f, _ in EXPORT_FILTERS)
        path, chosen = QtWidgets.QFileDialog.getSaveFileName(
            _main_window(), "Export {}".format(obj.Label), obj.Label + ".bdf", filters)
        if not path:
            return None
        fmt = dict(EXPORT_FILTERS).get(chosen)
        return export_result(obj, path, fmt)


def _sources_dictionary(obj, purpose):
    """The element dictionary of the result's sources (thicknesses, profiles), None when it has
    none or they cannot be read (said on the console)."""
    if not obj.Sources:
        return None
    try:
        from ..app import shapes

        return shapes.dictionary_from_document(list(obj.Sources), warnings=[])
    except (ValueError, RuntimeError) as exc:  # DictionaryError is a ValueError
        _warn("{} without thicknesses and profiles from the model: {}".format(purpose, exc))
    return None


def export_result(obj, path, fmt=None):
    """core.exports.export of the result's mesh, with the sources' dictionary when readable."""
    from ..core import exports

    shell = app_result.mesh(obj)
    if shell is None:
        _warn("{} holds no mesh".format(obj.Label))
        return None
    dictionary = _sources_dictionary(obj, "exporting")
    if fmt and os.path.splitext(path)[1].lower().lstrip(".") not in exports.FORMAT_ALIASES:
        path += "." + fmt  # the file dialog's filter names the format
    try:
        summary = exports.export(shell, path, dictionary=dictionary)
    except (OSError, ValueError) as exc:
        QtWidgets.QMessageBox.warning(_main_window(), "ShipMesh",
                                      "Cannot export {}:\n{}".format(path, exc))
        return None
    FreeCAD.Console.PrintMessage("ShipMesh: {} written to {}\n".format(
        obj.Label, os.path.abspath(path)))
    return summary


class MakeFemAnalysis(Command):
    name = "ShipMesh_MakeFemAnalysis"
    menutext = "Make FEM analysis"
    tooltip = ("Build a FEM workbench analysis of the selected mesh result (its mesh, a shell "
               "thickness per plate thickness, steel, a CalculiX solver) and open it there")
    is_active = "with_result"

    def Activated(self):
        return make_fem_analysis(selected_result())


def make_fem_analysis(obj, open_in_fem=True):
    """app.fem_export.make_analysis of the result's mesh in its own document, in one undoable
    transaction; the analysis is made FEM's active one. Where this FreeCAD leaves the beams out
    (shells and beam sections refused together), says so and offers the .inp, which keeps them.
    Returns the FemExport, None when nothing was built."""
    import json

    from ..app import fem_export

    shell = app_result.mesh(obj)
    if shell is None:
        _warn("{} holds no mesh".format(obj.Label))
        return None
    try:
        options = json.loads(obj.Options) if obj.Options else {}
    except ValueError:
        options = {}
    doc = obj.Document
    doc.openTransaction("ShipMesh: make FEM analysis")
    try:
        built = fem_export.make_analysis(shell, doc=doc,
                                         dictionary=_sources_dictionary(obj, "analysis"),
                                         **fem_export.solver_defaults(options))
        built.analysis.Label = "{} analysis".format(obj.Label)
    except (RuntimeError, ValueError) as exc:
        doc.abortTransaction()
        QtWidgets.QMessageBox.warning(_main_window(), "ShipMesh",
                                      "Cannot make a FEM analysis of {}:\n{}".format(
                                          obj.Label, exc))
        return None
    except BaseException:
        doc.abortTransaction()
        raise
    doc.commitTransaction()
    FreeCAD.Console.PrintMessage("ShipMesh: {} made: {nodes} nodes, {shells} shells, {beams} "
                                 "beams, {sections} beam sections, thicknesses {thick} mm\n"
                                 .format(built.analysis.Label, sections=len(built.beam_sections),
                                         thick=", ".join("{:g}".format(t) for t in built.summary[
                                             "shell_thicknesses"]), **built.summary))
    for note in built.notes:
        _warn(note)
    for helper in (built.plates_object, built.rods_object):
        if helper is not None and getattr(helper, "ViewObject", None) is not None:
            helper.ViewObject.Visibility = False  # the FemMesh shows the same, meshed
    if open_in_fem:
        open_analysis(built.analysis)
    unsectioned = fem_export.beams_without_section(built)
    if unsectioned:
        offer_inp(obj, unsectioned)
    return built


def open_analysis(analysis):
    """The FEM workbench, with ``analysis`` its active analysis and selected."""
    FreeCADGui.activateWorkbench("FemWorkbench")
    import FemGui

    if hasattr(FemGui, "setActiveAnalysis"):
        FemGui.setActiveAnalysis(analysis)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(analysis)
    if FreeCADGui.ActiveDocument is not None:
        FreeCADGui.SendMsgToActiveView("ViewFit")


def offer_inp(obj, beams):
    """Say that this FreeCAD's analysis holds the shells only, and offer the CalculiX .inp
    with shells and beams; returns the path written, None when declined."""
    version = ".".join(FreeCAD.Version()[:2])
    text = ("FreeCAD {} refuses beam sections and shell thicknesses in one CalculiX analysis: "
            "the analysis holds the shells, and its FemMesh the {} stiffener beams without a "
            "section, which its solver does not write.\n\nWrite a CalculiX .inp with the "
            "shells and the beams (their profiles and offsets) instead?".format(version, beams))
    box = QtWidgets.QMessageBox
    answer = box.question(_main_window(), "ShipMesh: beams left out", text,
                          box.Yes | box.No, box.Yes)
    if answer != box.Yes:
        return None
    path, _ = QtWidgets.QFileDialog.getSaveFileName(
        _main_window(), "Export {} with beams".format(obj.Label), obj.Label + ".inp",
        "Abaqus / CalculiX input (*.inp)")
    if not path:
        return None
    return export_result(obj, path, "inp")


class SetPlateProperties(Command):
    name = "ShipMesh_SetPlateProperties"
    menutext = "Set plate properties..."
    tooltip = "Set kind (plate, web, flange, stiffener...), thickness and id of the selection"
    is_active = "with_selection"

    def Activated(self):
        from . import task_plate

        objects = [o for o in FreeCADGui.Selection.getSelection()
                   if not app_result.is_result(o)]
        if not objects:
            _warn("select the plates or stiffeners to tag first")
            return None
        return task_plate.open_panel(objects)


class FineZone(Command):
    name = "ShipMesh_FineZone"
    menutext = "Fine-mesh zone"
    tooltip = ("Mark the selected vertices, edges or faces as hot spots (a bracket toe, an "
               "opening's corner, a stiffener's end): one zone each, meshed with t x t or "
               "50 x 50 mm elements within 10 elements of the spot")

    def Activated(self):
        return add_fine_zones(FreeCADGui.Selection.getSelectionEx("", 0))


def picked_points(selection):
    """[(label, point)] of a Gui.Selection.getSelectionEx("", 0) list, in global axes: one per
    picked vertex, edge or face (app.fine_zone.hot_spot), one per object picked whole; what has
    no shape (a zone, a result) is left out."""
    from ..app import fine_zone

    out = []
    for picked in selection:
        obj = picked.Object
        for sub in picked.SubElementNames or ("",):
            shape = fine_zone.picked_shape(obj, sub)
            if shape is None:
                continue
            where = "{}.{}".format(obj.Label, sub) if sub else obj.Label
            out.append((where.rstrip("."), fine_zone.hot_spot(shape)))
    return out


def add_fine_zones(selection, doc=None):
    """One zone per picked point (picked_points), made in one transaction that the zone panel
    commits (OK) or aborts (Cancel); None, with the reason on the console, when nothing is
    picked or another task dialog is open."""
    from . import task_fine_zone
    from .view_fine_zone import make_zone

    picked = picked_points(selection)
    if not picked:
        _warn("select the vertices, edges or faces at the hot spots first (a bracket toe's "
              "vertex, an opening's corner arc)")
        return None
    if FreeCADGui.Control.activeDialog():
        _warn("close the open task dialog first")
        return None
    doc = doc or FreeCAD.ActiveDocument
    doc.openTransaction("ShipMesh: fine-mesh zone")
    try:
        made = []
        for where, point in picked:
            zone = make_zone(doc, point)
            zone.Label = "FineZone {}".format(where)
            made.append(zone)
        doc.recompute()
    except Exception:
        doc.abortTransaction()
        raise
    return task_fine_zone.open_panel(made, transaction_open=True)


class ShowKinds(Command):
    name = "ShipMesh_ShowKinds"
    menutext = "Show kinds"
    tooltip = ("Colour the selection (or the whole document) by the kind ShipMesh recognises in "
               "each face: plating, web, flange, bracket, flat bar; again to restore the colours")
    accel = "S, K"

    def Activated(self):
        if shown_kinds():
            restore_colours()
            return None
        selection = [o for o in FreeCADGui.Selection.getSelection()
                     if not app_result.is_result(o)]
        counts = show_kinds(selection or [FreeCAD.ActiveDocument])
        FreeCAD.Console.PrintMessage("ShipMesh kinds: {}\n".format(counts))
        return counts


KIND_COLOURS = {  # (r, g, b) of each recognised kind in the 3D view
    "plate": (0.66, 0.74, 0.82),
    "web": (0.94, 0.55, 0.18),
    "flange": (0.30, 0.69, 0.31),
    "bracket": (0.61, 0.37, 0.71),
    "stiffener": (0.55, 0.10, 0.10),
}
_SAVED_COLOURS = {}  # (document, object name) -> (ShapeColor, DiffuseColor) before show_kinds


def shown_kinds():
    """True while show_kinds' colours are on (restore_colours takes them off)."""
    return bool(_SAVED_COLOURS)


def _face_objects(sources):
    from . import task_mesh

    out = []
    for source in sources:
        if isinstance(source, FreeCAD.Document):
            found = task_mesh._document_sources(source)
        else:
            found = task_mesh._shape_objects([source])
        out += [o for o in found if o not in out and getattr(o, "ViewObject", None) is not None]
    return out


def kind_colours(objects, warnings=None):
    """({object: [colour per face]}, kinds.summary) of the objects as the reader reads them:
    a face's plate id is its object's id (ShipMeshId or Label), or id.k for its k-th face
    (k-th solid for a thin solid, whose faces take its plate's or flat bar's colour)."""
    from ..app import kinds
    from ..app import shapes

    d = shapes.dictionary_from_document(list(objects), warnings=[] if warnings is None
                                        else warnings)
    found = kinds.plate_kinds(d)
    bars = set(d.rods)
    out = {}
    for obj in objects:
        shape = obj.Shape
        base = getattr(obj, shapes.ID_PROPERTY, "") or obj.Label
        solids, faces = shapes.solids_and_faces(shape)
        colours = {}
        for k, face in enumerate(faces):
            kind = found.get(shapes.part_id(base, k, len(faces)))
            if kind:
                colours[face.hashCode()] = KIND_COLOURS.get(kind["kind"])
        for k, solid in enumerate(solids):
            sid = shapes.part_id(base, k, len(solids))
            kind = found.get(sid)
            colour = KIND_COLOURS.get(kind["kind"]) if kind else (
                KIND_COLOURS["stiffener"] if sid in bars else None)
            for face in solid.Faces:
                colours[face.hashCode()] = colour
        out[obj] = [colours.get(f.hashCode()) for f in shape.Faces]
    return out, kinds.summary(d)


def show_kinds(sources):
    """Colour the faces of `sources` (objects or a document) by kind, keeping their colours
    for restore_colours; returns the counts line (kinds.summary)."""
    objects = _face_objects(sources)
    colours, counts = kind_colours(objects)
    for obj, per_face in colours.items():
        view = obj.ViewObject
        if not hasattr(view, "DiffuseColor"):
            continue
        key = (obj.Document.Name, obj.Name)
        _SAVED_COLOURS.setdefault(key, (tuple(view.ShapeColor), list(view.DiffuseColor)))
        base = tuple(view.ShapeColor[:3])
        view.DiffuseColor = [c or base for c in per_face] or [base]
    return counts


def restore_colours():
    """Put back the colours show_kinds changed (objects deleted meanwhile are skipped)."""
    for (doc_name, name), (shape_colour, diffuse) in list(_SAVED_COLOURS.items()):
        doc = FreeCAD.listDocuments().get(doc_name)
        obj = doc.getObject(name) if doc is not None else None
        if obj is not None and getattr(obj, "ViewObject", None) is not None:
            obj.ViewObject.ShapeColor = shape_colour
            obj.ViewObject.DiffuseColor = diffuse
    _SAVED_COLOURS.clear()


class OpenReport(Command):
    name = "ShipMesh_OpenReport"
    menutext = "Open report"
    tooltip = "Open the mesh report (indicators, histograms, defects) in the web browser"
    is_active = "with_result"

    def Activated(self):
        from .view_provider import open_report

        return open_report(selected_result())


COMMANDS = (MeshForClass, HighlightDegenerate, NextDefect, ImportDictionary, Export,
            MakeFemAnalysis, SetPlateProperties, ShowKinds, FineZone, OpenReport)
TOOLBAR = ["ShipMesh_ImportDictionary", "ShipMesh_SetPlateProperties", "ShipMesh_ShowKinds",
           "ShipMesh_FineZone", "ShipMesh_MeshForClass",
           "ShipMesh_HighlightDegenerate", "ShipMesh_NextDefect", "ShipMesh_OpenReport",
           "ShipMesh_Export", "ShipMesh_MakeFemAnalysis"]
MENU = ["ShipMesh_ImportDictionary", "ShipMesh_SetPlateProperties", "ShipMesh_ShowKinds",
        "ShipMesh_FineZone", "Separator",
        "ShipMesh_MeshForClass", "Separator", "ShipMesh_HighlightDegenerate",
        "ShipMesh_NextDefect", "ShipMesh_OpenReport", "Separator", "ShipMesh_Export",
        "ShipMesh_MakeFemAnalysis"]


def context_commands():
    """Commands for the tree / 3D view context menu, given the selection."""
    selection = FreeCADGui.Selection.getSelection()
    if any(app_result.is_result(o) for o in selection):
        return ["ShipMesh_MeshForClass", "ShipMesh_HighlightDegenerate", "ShipMesh_NextDefect",
                "ShipMesh_OpenReport", "ShipMesh_Export", "ShipMesh_MakeFemAnalysis"]
    if selection:
        return ["ShipMesh_SetPlateProperties", "ShipMesh_ShowKinds", "ShipMesh_FineZone",
                "ShipMesh_MeshForClass"]
    return []


def register():
    """Add every command to FreeCADGui once (safe to call again)."""
    known = set(FreeCADGui.listCommands())
    for cls in COMMANDS:
        if cls.name not in known:
            FreeCADGui.addCommand(cls.name, cls())
