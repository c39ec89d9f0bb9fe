"""Going to a defect cluster: zoom the 3D view to it, outline its elements, select its plates.

A defect is one entry of report.json's "defects" (centre, radius, elements, plates, worst
metrics...), worst first (app.result.defects). The task panel's table and the Next defect
command share the position kept here, one per result object.
"""

import math

import numpy as np

import FreeCAD
import FreeCADGui

from ..app import result as app_result
from .view_provider import zoom_to

_position = {}  # (document name, result name) -> index of the defect shown last
_last = []  # the result stepped through last (selecting its plates deselects it)


def _key(obj):
    return (obj.Document.Name, obj.Name)


def current_result(doc=None):
    """The result to step through: the selected one, else the one stepped through last, else
    the newest in the active document."""
    for obj in FreeCADGui.Selection.getSelection():
        if app_result.is_result(obj):
            return obj
    doc = doc or FreeCAD.ActiveDocument
    if doc is None:
        return None
    for obj in _last:
        if app_result.is_alive(obj) and obj.Document is doc:
            return obj
    found = app_result.find_results(doc)
    return found[-1] if found else None


def show(obj, index, view=None):
    """Show defect ``index`` of result ``obj``; returns the defect dict (None if out of range)."""
    listed = app_result.defects(obj)
    if not 0 <= index < len(listed):
        return None
    defect = listed[index]
    _position[_key(obj)] = index
    _last[:] = [obj]
    vp = getattr(obj.ViewObject, "Proxy", None) if obj.ViewObject else None
    sphere = focus_sphere(obj, defect)
    reveal = None
    if sphere is not None and FreeCADGui.ActiveDocument is not None:
        centre, radius, normal = sphere
        direction = zoom_to(centre, radius, view, normal)
        if normal is not None:  # cut away what stands between the eye and the defect
            reveal = (np.asarray(centre) - direction * radius, direction)
    if vp is not None and hasattr(vp, "focus"):
        vp.focus(defect.get("element_indices") or [], reveal)
    FreeCADGui.Selection.clearSelection()
    for source, subs in app_result.source_objects_for_plates(obj, defect.get("plates") or []):
        if subs:
            FreeCADGui.Selection.addSelection(source, subs)
        else:
            FreeCADGui.Selection.addSelection(source)
    return defect


def focus_sphere(obj, defect, context=4.0):
    """(centre, radius, normal) to frame a defect: its elements' box, widened so that at least
    ``context`` element sizes of the surrounding mesh show around it, and their mean normal
    (None without element indices)."""
    indices = defect.get("element_indices")
    normal = None
    if indices:
        box = app_result.element_bound_box(obj, indices)
        centre = (box.Center.x, box.Center.y, box.Center.z)
        radius = 0.5 * box.DiagonalLength
        normal = app_result.mean_normal(obj, indices)
    elif defect.get("centre") is not None:
        centre, radius = defect["centre"], float(defect.get("radius") or 0.0)
    else:
        return None
    count, area = defect.get("elements") or 0, defect.get("area") or 0.0
    size = math.sqrt(area / count) if count and area else radius
    return centre, max(1.3 * radius, context * size, 1.0), normal


def clear(obj):
    """Back to the whole mesh: no outline, nothing cut away."""
    vp = getattr(obj.ViewObject, "Proxy", None) if obj.ViewObject else None
    if vp is not None and hasattr(vp, "focus"):
        vp.focus([])
    _position.pop(_key(obj), None)


def next_index(obj):
    """Index of the defect after the one shown last (wrapping), or None when there is none."""
    count = len(app_result.defects(obj))
    if not count:
        return None
    last = _position.get(_key(obj))
    return 0 if last is None else (last + 1) % count


def show_next(obj, view=None):
    index = next_index(obj)
    return None if index is None else show(obj, index, view)


def describe(defect):
    """One line for the log or status bar."""
    plates = ", ".join(str(p) for p in (defect.get("plates") or [])[:4])
    more = len(defect.get("plates") or []) - 4
    if more > 0:
        plates += " +{}".format(more)
    return "{} elements ({} degenerate) on {}".format(
        defect.get("elements", "?"), defect.get("degenerate", 0), plates or "?")
