"""The fine-mesh zone panel: size, "use plate thickness" and radius of new or edited zones.

The panel owns one transaction: the Fine-mesh zone command opens it before it makes the zones,
the panel itself when it edits zones (double-click). Every change is set on the zones at once,
so the sphere follows the fields; OK commits the transaction (one undo step), Cancel aborts it:
new zones are gone, edited ones are as they were.
"""

import FreeCAD
import FreeCADGui

from ..core import zones as core_zones
from . import resources
from .qt import QtGui
from .qt import QtWidgets
from .qt import enum_int
from .qt import forget_when_destroyed

EDIT_TRANSACTION = "ShipMesh: edit fine-mesh zone"


class TaskFineZonePanel:
    """Size, thickness and radius of ``zones`` (several are set alike).

    Attributes: zones (the zone objects), doc (their document), form (the .ui widget).
    """

    def __init__(self, zones, transaction_open=False):
        self.zones = list(zones)
        self.doc = self.zones[0].Document
        if not transaction_open:
            self.doc.openTransaction(EDIT_TRANSACTION)
        self.form = FreeCADGui.PySideUic.loadUi(resources.ui("TaskFineZone"))
        forget_when_destroyed(self.form)
        self.form.setWindowIcon(QtGui.QIcon(resources.icon("ShipMesh_FineZone")))
        names = ", ".join(z.Label for z in self.zones[:4])
        more = len(self.zones) - 4
        self.form.l_zones.setText("{} zone{}: {}{}".format(
            len(self.zones), "" if len(self.zones) == 1 else "s", names,
            " and {} more".format(more) if more > 0 else ""))
        first = self.zones[0]
        self.form.sb_size.setValue(float(first.Size.Value))
        self.form.ck_thickness.setChecked(bool(first.UseThickness))
        self.form.sb_radius.setValue(float(first.Radius.Value))
        self.form.sb_size.valueChanged.connect(self.changed)
        self.form.ck_thickness.toggled.connect(self.changed)
        self.form.sb_radius.valueChanged.connect(self.changed)
        self._show_reach()

    def values(self):
        f = self.form
        return {"size": f.sb_size.value(), "use_thickness": f.ck_thickness.isChecked(),
                "radius": f.sb_radius.value()}

    def changed(self, *_):
        """Set the fields on every zone (the spheres redraw on the change)."""
        values = self.values()
        for zone in self.zones:
            zone.Size = values["size"]
            zone.UseThickness = values["use_thickness"]
            zone.Radius = values["radius"]
        self._show_reach()

    def _show_reach(self):
        values = self.values()
        self.form.sb_size.setEnabled(not values["use_thickness"])
        size = "t" if values["use_thickness"] else "{:g} mm".format(values["size"])
        if values["radius"] > 0:
            text = "Elements of {} within {:g} mm of the hot spot".format(size, values["radius"])
        elif values["use_thickness"]:
            text = ("Elements of t within {:g} t of the hot spot, t the thickness of the plate "
                    "there (the sphere shows {:g} x the size)".format(
                        core_zones.RADIUS_ELEMENTS, core_zones.RADIUS_ELEMENTS))
        else:
            text = "Elements of {} within {:g} mm of the hot spot ({:g} elements)".format(
                size, core_zones.RADIUS_ELEMENTS * values["size"], core_zones.RADIUS_ELEMENTS)
        self.form.l_reach.setText(text)

    def getStandardButtons(self):
        return enum_int(QtWidgets.QDialogButtonBox.Ok | QtWidgets.QDialogButtonBox.Cancel)

    def accept(self):
        self.changed()
        self.doc.recompute()
        self.doc.commitTransaction()
        self._close()
        return True

    def reject(self):
        self.doc.abortTransaction()
        self.doc.recompute()
        self._close()
        return True

    def _close(self):
        if _panel and _panel[0] is self:
            _panel.clear()
        guidoc = FreeCADGui.getDocument(self.doc.Name)
        if guidoc is not None and guidoc.getInEdit() is not None:
            guidoc.resetEdit()  # opened by double-click: unsetEdit closes the dialog
        else:
            FreeCADGui.Control.closeDialog()


_panel = []  # the open zone panel, for active_panel


def active_panel():
    """The open fine-mesh zone panel, or None."""
    if _panel and FreeCADGui.Control.activeDialog():
        return _panel[0]
    return None


def open_panel(zones, transaction_open=False):
    """Show the panel for ``zones``; None (said on the console) while another dialog is open."""
    if FreeCADGui.Control.activeDialog():
        FreeCAD.Console.PrintWarning("ShipMesh: close the open task dialog first\n")
        return None
    panel = TaskFineZonePanel(zones, transaction_open)
    _panel[:] = [panel]
    FreeCADGui.Control.showDialog(panel)
    return panel
