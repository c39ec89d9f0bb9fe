"""The ShipMeshResult document object: a finished mesh, its report and its indicators.

The mesh (mesh.npz), report.json and report.html of a headless run are kept in the document with
App::PropertyFileIncluded, so they are written into the FCStd and come back on reopen; the proxy
only caches what it read from them (nothing of it is pickled). Sources links the objects that
were meshed; a recompute after one of them changed sets OutOfDate.

Public API (App side, no GUI needed):
    obj = create(doc)                          # a new, empty result
    apply_run(obj, outdir, sources, options)   # fill it from a run's output folder
    mesh(obj), report(obj), classes(obj) (core.quality.ElementQuality), defects(obj)
    fine_zones(obj) (report.json's fine_zones rows), zone_flags(obj) -> (inside, meets) of
    core.zones.zone_rule(shell, rows, centroids),
    zone_summary(obj) -> "fine-mesh zones: N elements, M outside the rule" or ""
    find_results(doc), is_result(obj)
The GUI (freecad_shipmesh.gui.view_provider.make_result) adds the coloured view.
"""

import hashlib
import json
import os

import numpy as np

import FreeCAD

from ..core import quality
from ..core import zones as core_zones
from ..core.mesh import ShellMesh
from ..core.options import MeshOptions
from .proxy import Stateless

TYPE = "ShipMeshResult"
INDICATORS = (
    # property, report.json key, type
    ("EtaBar", "eta_bar", "App::PropertyFloat"),
    ("Xi", "xi", "App::PropertyFloat"),
    ("Tau", "tau", "App::PropertyFloat"),
    ("Lambda", "lambda", "App::PropertyFloat"),
    ("SICN", "sicn", "App::PropertyFloat"),
    ("Elements", "elements", "App::PropertyInteger"),
    ("Quads", "quads", "App::PropertyInteger"),
    ("Triangles", "triangles", "App::PropertyInteger"),
    ("Nodes", "nodes", "App::PropertyInteger"),
    ("Beams", "beams", "App::PropertyInteger"),
    ("NonConforming", "non_conforming", "App::PropertyInteger"),
    ("Degenerate", "degenerate", "App::PropertyInteger"),
)
FILES = (
    # property, file in the run's output folder, tooltip
    ("Mesh", "mesh.npz", "The mesh (core.mesh.ShellMesh.save_npz), saved inside the document"),
    ("Report", "report.json", "The run's report.json, saved inside the document"),
    ("ReportHtml", "report.html", "The run's report.html, saved inside the document"),
)


def sorted_defects(listed):
    """report.json's defect clusters, worst first (by their rank where they carry one)."""
    return sorted(listed, key=lambda d: d.get("rank", len(listed) + 1))


# ------------------------------------------------------------------------------------------------
# The document object


def _add(obj, kind, name, group, tooltip, read_only=True):
    if name not in obj.PropertiesList:
        obj.addProperty(kind, name, group, tooltip)
        if read_only:
            obj.setEditorMode(name, 1)


class ShipMeshResult(Stateless):
    """Proxy of the App::FeaturePython result. State lives in properties, never in the pickle."""

    def __init__(self, obj):
        obj.Proxy = self
        self.setup(obj)

    def setup(self, obj):
        """Add the properties a result has (also run on restore, for older files)."""
        _add(obj, "App::PropertyString", "ShipMeshType", "Base", "Type marker", read_only=True)
        obj.setEditorMode("ShipMeshType", 2)
        obj.ShipMeshType = TYPE
        _add(obj, "App::PropertyLinkList", "Sources", "ShipMesh", "The objects that were meshed")
        _add(obj, "App::PropertyBool", "OutOfDate", "ShipMesh",
             "True once a source object changed after meshing: mesh again")
        _add(obj, "App::PropertyString", "SourceSignature", "ShipMesh",
             "Fingerprint of the sources when meshed")
        obj.setEditorMode("SourceSignature", 2)
        _add(obj, "App::PropertyString", "Options", "ShipMesh", "Mesh options used (JSON)")
        _add(obj, "App::PropertyString", "FineZones", "ShipMesh",
             "The run's fine-mesh zones: report.json's fine_zones rows (JSON); empty when it "
             "had none")
        for name, _, tooltip in FILES:
            _add(obj, "App::PropertyFileIncluded", name, "Files", tooltip)
        for name, key, kind in INDICATORS:
            _add(obj, kind, name, "Indicators", "report.json '{}'".format(key))
        self._cache = {}

    def onDocumentRestored(self, obj):
        self.setup(obj)

    def onChanged(self, obj, prop):
        if prop == "Mesh":
            # apply_run hands over what it already read, so the view builds once
            self._cache = getattr(self, "_incoming", None) or {}
            self._incoming = None
        elif prop == "Report":
            for key in ("report", "defects"):
                getattr(self, "_cache", {}).pop(key, None)
        elif prop == "FineZones":
            for key in ("fine_zones", "zone_flags"):
                getattr(self, "_cache", {}).pop(key, None)

    def execute(self, obj):
        """Recompute never re-meshes (that is the task panel's job); it only notices change."""
        if obj.SourceSignature and not obj.OutOfDate:
            if source_signature(obj.Sources) != obj.SourceSignature:
                obj.OutOfDate = True

    def cached(self, obj, key, make):
        """make(obj), computed once per loaded mesh; an empty answer (None) is not kept."""
        cache = getattr(self, "_cache", None)
        if cache is None:
            cache = self._cache = {}
        if key not in cache:
            value = make(obj)
            if value is None:
                return None
            cache[key] = value
        return cache[key]



def is_result(obj):
    return getattr(obj, "ShipMeshType", None) == TYPE


def is_alive(obj):
    """True while ``obj`` is in its document (not deleted, not undone, document open)."""
    try:
        return obj is not None and obj.Document.getObject(obj.Name) is obj
    except (ReferenceError, RuntimeError, AttributeError):
        return False


def find_results(doc):
    return [o for o in doc.Objects if is_result(o)]


def create(doc, name="ShipMeshResult"):
    """A new, empty result object in ``doc`` (no view provider: see gui.view_provider)."""
    obj = doc.addObject("App::FeaturePython", name)
    ShipMeshResult(obj)
    obj.Label = "ShipMesh result"
    return obj


def _fingerprint(obj):
    parts = [obj.Name]
    shape = getattr(obj, "Shape", None)
    if shape is not None and not shape.isNull():
        box = shape.BoundBox
        parts += [shape.ShapeType, len(shape.Vertexes), len(shape.Edges), len(shape.Faces),
                  "{:.6g}".format(shape.Area), "{:.6g}".format(shape.Length),
                  ",".join("{:.6g}".format(v) for v in (box.XMin, box.YMin, box.ZMin, box.XMax,
                                                        box.YMax, box.ZMax))]
        parts += ["{:.6g}".format(v) for v in shape.Placement.toMatrix().A]
    for prop in ("ShipMeshKind", "ShipMeshThickness", "ShipMeshId"):
        if prop in obj.PropertiesList:
            parts.append("{}={}".format(prop, getattr(obj, prop)))
    return "|".join(str(p) for p in parts)


def source_signature(objects):
    """A hash of what meshing read from the sources (shape geometry and ShipMesh properties)."""
    digest = hashlib.sha1()
    for obj in objects:
        digest.update(_fingerprint(obj).encode("utf-8"))
    return digest.hexdigest()


def apply_run(obj, outdir, sources=(), options=None):
    """Fill ``obj`` from a finished run's folder (mesh.npz, report.json[, report.html]).

    Everything is read and checked before the object is touched. Call it inside the caller's
    transaction: it only sets properties, so one undo takes it back.
    """
    paths = {name: os.path.join(outdir, filename) for name, filename, _ in FILES}
    with open(paths["Report"], encoding="utf-8") as handle:
        data = json.load(handle)
    shell = ShellMesh.load_npz(paths["Mesh"])
    flags = quality.element_quality(shell, _quality_options(data.get("options")))
    counted = {"non_conforming": int(np.count_nonzero(~flags.conforming)),
               "degenerate": int(np.count_nonzero(flags.degenerate)),
               "elements": shell.n_shells, "quads": len(shell.quads),
               "triangles": len(shell.triangles), "nodes": len(shell.nodes),
               "beams": len(shell.beams)}
    obj.Sources = list(sources)
    obj.SourceSignature = source_signature(sources)
    obj.OutOfDate = False
    used = options if options is not None else data.get("options")
    obj.Options = json.dumps(used, sort_keys=True) if isinstance(used, dict) else ""
    for name, key, kind in INDICATORS:
        value = data.get(key)
        if value is None:
            value = counted.get(key, 0.0)
        setattr(obj, name, int(value) if kind.endswith("Integer") else float(value))
    rows = data.get("fine_zones")
    obj.FineZones = json.dumps(rows) if isinstance(rows, list) and rows else ""
    obj.Report = paths["Report"]
    if os.path.exists(paths["ReportHtml"]):
        obj.ReportHtml = paths["ReportHtml"]
    obj.Proxy._incoming = {"mesh": shell, "report": data, "classes": flags}
    obj.Mesh = paths["Mesh"]  # last: the view provider redraws on this one
    return obj


def _quality_options(opts):
    """MeshOptions carrying the degenerate-triangle limits a run used (its options dict)."""
    opts = opts if isinstance(opts, dict) else {}
    defaults = MeshOptions()
    return MeshOptions(
        degenerate_angle=float(opts.get("degenerate_angle") or defaults.degenerate_angle),
        degenerate_ratio=float(opts.get("degenerate_ratio") or defaults.degenerate_ratio))


def _stored_options(obj):
    try:
        return json.loads(obj.Options) if obj.Options else {}
    except ValueError:
        return {}


def mesh(obj):
    """The result's ShellMesh (read once from the included file), or None when empty."""
    def make(o):
        path = o.Mesh
        return ShellMesh.load_npz(path) if path and os.path.exists(path) else None
    return obj.Proxy.cached(obj, "mesh", make)


def report(obj):
    """The result's report.json as a dict ({} when empty)."""
    def make(o):
        path = o.Report
        if not path or not os.path.exists(path):
            return {}
        with open(path, encoding="utf-8") as handle:
            return json.load(handle)
    return obj.Proxy.cached(obj, "report", make)


def classes(obj):
    """Per-element core.quality.ElementQuality of the result's mesh, or None when empty."""
    def make(o):
        shell = mesh(o)
        if shell is None:
            return None
        return quality.element_quality(shell, _quality_options(_stored_options(o)))
    return obj.Proxy.cached(obj, "classes", make)


def defects(obj):
    """Defect clusters, worst first: report.json's 'defects', else computed from the mesh."""
    def make(o):
        listed = report(o).get("defects")
        if isinstance(listed, list):
            return sorted_defects(listed)
        shell = mesh(o)
        return [] if shell is None else quality.defects(shell, classes(o))
    return obj.Proxy.cached(obj, "defects", make)


def _zone_row(row):
    """A fine_zones row with a point, a size and a radius that can be used, else None."""
    try:
        at = [float(v) for v in row["at"]]
        size, radius = float(row["size"]), float(row["radius"])
    except (KeyError, TypeError, ValueError):
        return None
    values = at + [size, radius]
    if len(at) != 3 or not all(np.isfinite(values)) or size <= 0 or radius <= 0:
        return None
    return dict(row, at=at, size=size, radius=radius)


def fine_zones(obj):
    """The run's fine-mesh zones, report.json's fine_zones rows (at, size, radius, name...),
    from FineZones; a result of a version before that property falls back on its report."""
    def make(o):
        text = getattr(o, "FineZones", "")
        try:
            rows = json.loads(text) if text else report(o).get("fine_zones")
        except ValueError:
            rows = None
        rows = [_zone_row(r) for r in rows] if isinstance(rows, list) else []
        return [r for r in rows if r is not None]
    return obj.Proxy.cached(obj, "fine_zones", make)


def zone_flags(obj):
    """core.zones.zone_rule of the result's mesh and zones, or None without a mesh."""
    def make(o):
        shell, flags = mesh(o), classes(o)
        if shell is None or flags is None:
            return None
        return core_zones.zone_rule(shell, fine_zones(o),
                                    np.asarray(flags.centroid, dtype=float))
    return obj.Proxy.cached(obj, "zone_flags", make)


def zone_summary(obj):
    """One line on the zones' elements for the panel and the console; "" without zones."""
    found = zone_flags(obj) if fine_zones(obj) else None
    if found is None:
        return ""
    inside, meets = found
    count = int(np.count_nonzero(inside))
    return "fine-mesh zones: {} elements, {} outside the rule".format(
        count, count - int(np.count_nonzero(meets)))


def source_objects_for_plates(obj, plate_ids):
    """(object, sub-element names) pairs holding the given plate ids, for selecting them.

    A plate id is an object's ShipMeshId or Label (app.shapes.dictionary_from_document), or
    '<that>.<k>' for the k-th face of an object with several faces.
    """
    wanted = set(str(p) for p in plate_ids)
    found = {}
    for source in list(obj.Sources) or list(obj.Document.Objects):
        keys = {source.Label, str(getattr(source, "ShipMeshId", "") or "")} - {""}
        if keys & wanted:
            found.setdefault(source.Name, (source, set()))
        for pid in wanted:
            head, _, tail = pid.rpartition(".")
            if head in keys and tail.isdigit():
                found.setdefault(source.Name, (source, set()))[1].add("Face" + tail)
    return [(o, sorted(subs)) for o, subs in found.values()]


def element_bound_box(obj, element_indices):
    """FreeCAD.BoundBox of the given shell elements (quads first numbering)."""
    shell = mesh(obj)
    quads, tris = element_corners(shell, element_indices)
    xyz = shell.nodes[np.concatenate([quads.ravel(), tris.ravel()])]
    lo, hi = xyz.min(axis=0), xyz.max(axis=0)
    return FreeCAD.BoundBox(*lo.tolist(), *hi.tolist())


def element_corners(shell, element_indices):
    """(quads, triangles): the node indices of the given shell elements (quads-first numbering)."""
    idx = np.asarray(element_indices, dtype=np.int64)
    nq = len(shell.quads)
    return shell.quads[idx[idx < nq]], shell.triangles[idx[idx >= nq] - nq]


def mean_normal(obj, element_indices):
    """Unit mean normal (area-weighted, sign-aligned) of the given elements, or None."""
    shell = mesh(obj)
    quads, tris = element_corners(shell, element_indices)
    n = shell.nodes
    parts = [np.cross(n[quads[:, 2]] - n[quads[:, 0]], n[quads[:, 3]] - n[quads[:, 1]]),
             np.cross(n[tris[:, 1]] - n[tris[:, 0]], n[tris[:, 2]] - n[tris[:, 0]])]
    normals = np.concatenate(parts)
    if not len(normals):
        return None
    ref = normals[np.argmax(np.linalg.norm(normals, axis=1))]
    normals = np.where((normals @ ref)[:, None] < 0, -normals, normals)
    total = normals.sum(axis=0)
    length = np.linalg.norm(total)
    return total / length if length > 0 else None
