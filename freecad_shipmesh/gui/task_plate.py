"""Set plate properties: the ShipMeshKind / ShipMeshThickness / ShipMeshId / ShipMeshProfile
properties that app.shapes.dictionary_from_document reads, on the selected objects, in one
undoable step. A profile string is checked by core.profiles here, so a bad one never reaches
the document (the headless run would refuse it, naming the stiffener)."""

import FreeCAD
import FreeCADGui

from ..core import profiles
from . import resources
from .qt import QtGui
from .qt import QtWidgets
from .qt import enum_int
from .qt import forget_when_destroyed


def _shapes():
    from ..app import shapes

    return shapes


def set_properties(obj, kind=None, thickness=None, element_id=None, profile=None):
    """Add (where missing) and set the ShipMesh properties of ``obj``; None leaves one alone.

    The property types are app.shapes' own (an enumeration, a float in mm with 0 for 'not
    given', a string), so imported and hand-tagged objects read the same way. ``profile``: a
    core.profiles string, stored canonical; "" clears it; ProfileError (a ValueError) for
    one that is not a profile.
    """
    shapes = _shapes()
    group = shapes.PROPERTY_GROUP
    if kind is not None:
        if kind not in shapes.OBJECT_KINDS:
            raise ValueError("unknown kind {!r} (one of {})".format(
                kind, ", ".join(shapes.OBJECT_KINDS)))
        if shapes.KIND_PROPERTY not in obj.PropertiesList:
            obj.addProperty("App::PropertyEnumeration", shapes.KIND_PROPERTY, group,
                            "What the mesher makes of this object")
        setattr(obj, shapes.KIND_PROPERTY, list(shapes.OBJECT_KINDS))
        setattr(obj, shapes.KIND_PROPERTY, kind)
    if thickness is not None:
        if shapes.THICKNESS_PROPERTY not in obj.PropertiesList:
            obj.addProperty("App::PropertyFloat", shapes.THICKNESS_PROPERTY, group,
                            "Plate thickness in mm (0: not given)")
        setattr(obj, shapes.THICKNESS_PROPERTY, float(thickness))
    if element_id is not None:
        if shapes.ID_PROPERTY not in obj.PropertiesList:
            obj.addProperty("App::PropertyString", shapes.ID_PROPERTY, group,
                            "Id of this element in the element dictionary")
        setattr(obj, shapes.ID_PROPERTY, str(element_id))
    if profile is not None:
        text = str(profile).strip()
        shapes.set_profile(obj, profiles.parse(text).name if text else "")


def apply(objects, kind=None, thickness=None, element_id=None, profile=None):
    """set_properties on every object in one transaction; several objects get '<id>-<n>'."""
    objects = list(objects)
    if not objects:
        return
    if profile:
        profiles.parse(profile)  # refused before the transaction opens
    doc = objects[0].Document
    doc.openTransaction("ShipMesh: set plate properties")
    try:
        for n, obj in enumerate(objects, start=1):
            oid = element_id
            if element_id and len(objects) > 1:
                oid = "{}-{}".format(element_id, n)
            set_properties(obj, kind, thickness, oid, profile)
    except Exception:
        doc.abortTransaction()
        raise
    doc.commitTransaction()
    doc.recompute()


def is_edge_object(obj):
    """True for an object whose shape has edges and no faces: a stiffener or edge line, the
    objects a profile is for."""
    shape = getattr(obj, "Shape", None)
    return shape is not None and not shape.isNull() and bool(shape.Edges) and not shape.Faces


def profile_text(text):
    """The panel's line under the profile field: the section the string gives, or why it is
    not a profile ('' for an empty field)."""
    text = text.strip()
    if not text:
        return ""
    try:
        section = profiles.parse(text)
    except profiles.ProfileError as exc:
        return str(exc)
    return "{}: A = {:.0f} mm\u00b2, centroid {:.1f} mm above the plate{}".format(
        section.name, section.area, section.centroid,
        ", opposite the normal" if section.reversed else "")


class TaskPlatePanel:
    """Kind, thickness, id and (for edges) profile of the selected objects; OK applies,
    Cancel changes nothing."""

    def __init__(self, objects):
        self.objects = list(objects)
        shapes = _shapes()
        self.form = FreeCADGui.PySideUic.loadUi(resources.ui("TaskPlateProperties"))
        forget_when_destroyed(self.form)
        self.form.setWindowIcon(QtGui.QIcon(resources.icon("ShipMesh_SetPlateProperties")))
        self.form.cb_kind.addItems(list(shapes.OBJECT_KINDS))
        names = ", ".join(o.Label for o in self.objects[:6])
        more = len(self.objects) - 6
        self.form.l_selection.setText("{} object{}: {}{}".format(
            len(self.objects), "" if len(self.objects) == 1 else "s", names,
            " and {} more".format(more) if more > 0 else ""))
        first = self.objects[0] if self.objects else None
        if first is not None:
            kind = getattr(first, shapes.KIND_PROPERTY, None)
            if isinstance(kind, str) and kind in shapes.OBJECT_KINDS:
                self.form.cb_kind.setCurrentIndex(shapes.OBJECT_KINDS.index(kind))
            value = getattr(first, shapes.THICKNESS_PROPERTY, None)
            if isinstance(value, (int, float)):
                self.form.sb_thickness.setValue(float(value))
            if len(self.objects) == 1:
                self.form.le_id.setText(str(getattr(first, shapes.ID_PROPERTY, "") or ""))
        self.form.le_id.textEdited.connect(lambda _: self.form.ck_id.setChecked(True))
        edges = bool(self.objects) and all(is_edge_object(o) for o in self.objects)
        if first is not None:
            self.form.le_profile.setText(str(getattr(first, shapes.PROFILE_PROPERTY, "") or ""))
        self.form.ck_profile.setChecked(edges)
        if edges:  # lines: a stiffener unless tagged otherwise, and no plate thickness
            if getattr(first, shapes.KIND_PROPERTY, None) not in shapes.OBJECT_KINDS:
                self.form.cb_kind.setCurrentIndex(shapes.OBJECT_KINDS.index("stiffener"))
            self.form.ck_thickness.setChecked(False)
        self.form.le_profile.textChanged.connect(self._profile_changed)
        self.form.le_profile.textEdited.connect(lambda _: self.form.ck_profile.setChecked(True))
        self._profile_changed(self.form.le_profile.text())

    def _profile_changed(self, text):
        self.form.l_profile.setText(profile_text(text))

    def values(self):
        f = self.form
        return {
            "kind": f.cb_kind.currentText() if f.ck_kind.isChecked() else None,
            "thickness": f.sb_thickness.value() if f.ck_thickness.isChecked() else None,
            "element_id": f.le_id.text().strip() or None if f.ck_id.isChecked() else None,
            "profile": f.le_profile.text().strip() if f.ck_profile.isChecked() else None,
        }

    def getStandardButtons(self):
        return enum_int(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)

    def accept(self):
        try:
            apply(self.objects, **self.values())
        except (ValueError, RuntimeError) as exc:
            QtWidgets.QMessageBox.warning(self.form, "ShipMesh", str(exc))
            return False
        FreeCADGui.Control.closeDialog()
        return True

    def reject(self):
        FreeCADGui.Control.closeDialog()
        return True


def open_panel(objects):
    if FreeCADGui.Control.activeDialog():
        FreeCAD.Console.PrintWarning("ShipMesh: close the open task dialog first\n")
        return None
    panel = TaskPlatePanel(objects)
    FreeCADGui.Control.showDialog(panel)
    return panel
