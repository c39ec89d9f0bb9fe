"""The ShipMeshResult's 3D view: quads drawn as quads, coloured by quality, degenerate triangles
standing out in every colour mode.

One SoCoordinate3 holds the nodes; faces are one SoIndexedFaceSet (4-index quads, then 3-index
triangles) with a per-face colour; element edges, beams, degenerate outlines and the focused defect
are SoIndexedLineSets over the same coordinates. Every index array is built with numpy and handed
to Coin in one setValues call, so 130,000 elements draw in about a second.
"""

import math

import numpy as np

import FreeCAD
import FreeCADGui
from pivy import coin

from ..app import result as app_result
from ..app.proxy import Stateless
from . import preferences
from . import resources

COLOR_MODES = ["Conformity", "Eta", "Plate", "Fine zones"]  # append only: files keep the index
FADED = (0.72, 0.73, 0.77)  # grey enough to stay visible on a white background
EDGE_MIN_PIXELS = 50.0  # screen pixels per element (of the mesh's box) below which edges hide
# Faces are drawn unlit (Coin lights only the diffuse colour per face, so any lighting mixes the
# first face's emissive colour into every face) with a fixed shade baked in per face: colours stay
# true, and a deck still reads apart from the web below it.
LIGHT = np.array([0.35, 0.55, 0.76])  # world direction of the baked light
SHADE = (0.72, 0.28)  # shade = a + b * |normal . LIGHT|


def make_result(doc, name="ShipMeshResult"):
    """Create an empty result object with its view provider (the GUI's entry point)."""
    obj = app_result.create(doc, name)
    if FreeCAD.GuiUp and obj.ViewObject is not None:
        ViewProviderShipMeshResult(obj.ViewObject)
    return obj


def _index_list(connectivity):
    """Coin coordIndex of (E, k) connectivity: k indices then -1 per row, as a flat list."""
    if len(connectivity) == 0:
        return []
    rows = np.hstack([connectivity, np.full((len(connectivity), 1), -1, dtype=np.int64)])
    return rows.ravel().tolist()


def _set(field, values):
    """field.setValues from a numpy array in one call (a list where this pivy takes no array)."""
    field.setNum(0)
    if len(values) == 0:
        return
    try:
        field.setValues(0, len(values), values)
    except TypeError:
        field.setValues(0, len(values), np.asarray(values).tolist())


def unique_edges(shell):
    """(E, 2) unique element edges of the shell elements, each once."""
    parts = [np.stack([q, np.roll(q, -1, axis=1)], axis=2).reshape(-1, 2)
             for q in (shell.quads, shell.triangles) if len(q)]
    if not parts:
        return np.zeros((0, 2), dtype=np.int64)
    edges = np.sort(np.concatenate(parts), axis=1)
    keys = np.unique(edges[:, 0] * (len(shell.nodes) + 1) + edges[:, 1])
    return np.stack([keys // (len(shell.nodes) + 1), keys % (len(shell.nodes) + 1)], axis=1)


def element_edges(shell, indices):
    """(E, 2) edges of the given shell elements (quads-first numbering)."""
    parts = [np.stack([conn, np.roll(conn, -1, axis=1)], axis=2).reshape(-1, 2)
             for conn in app_result.element_corners(shell, indices) if len(conn)]
    return np.concatenate(parts) if parts else np.zeros((0, 2), dtype=np.int64)


def _hsv_to_rgb(h, s, v):
    i = np.floor(h * 6.0).astype(int) % 6
    f = h * 6.0 - np.floor(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    table = np.stack([np.stack(c, axis=-1) for c in
                      ((v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q))])
    return table[i, np.arange(len(h))]


def face_shade(shell):
    """(Q+T,) brightness of each face under the fixed LIGHT, from its normal (either side)."""
    n = shell.nodes
    q, t = shell.quads, shell.triangles
    normals = np.concatenate([
        np.cross(n[q[:, 2]] - n[q[:, 0]], n[q[:, 3]] - n[q[:, 1]]),
        np.cross(n[t[:, 1]] - n[t[:, 0]], n[t[:, 2]] - n[t[:, 0]]),
    ])
    length = np.linalg.norm(normals, axis=1)
    cos = np.abs(normals @ (LIGHT / np.linalg.norm(LIGHT))) / np.where(length > 0, length, 1.0)
    return SHADE[0] + SHADE[1] * cos


def eta_colors(eta):
    """Red (eta 0) through yellow (0.5) to green (1)."""
    e = np.clip(np.nan_to_num(eta, nan=0.0), 0.0, 1.0)[:, None]
    red, yellow, green = (np.array(c) for c in ((0.85, 0.12, 0.1), (0.98, 0.85, 0.2),
                                                (0.2, 0.68, 0.3)))
    low = red + (yellow - red) * (e / 0.5)
    high = yellow + (green - yellow) * ((e - 0.5) / 0.5)
    return np.where(e < 0.5, low, high)


def plate_colors(n_plates):
    """Distinct soft colours, one per plate (golden-ratio hues)."""
    hue = (np.arange(n_plates) * 0.618033988749895 + 0.1) % 1.0
    return _hsv_to_rgb(hue, np.full(n_plates, 0.42), np.full(n_plates, 0.93))


def face_colors(shell, flags, mode, colors, highlight=False, zone=None):
    """(Q+T, 3) colour of every shell element in the given mode (quads first). ``zone``: the
    (inside, meets) of core.zones.zone_rule, for "Fine zones" (None: no zone, all grey)."""
    n = shell.n_shells
    neutral = np.asarray(colors["ColorNeutral"])
    if highlight:
        out = np.tile(np.asarray(FADED), (n, 1))
    elif mode == "Fine zones":
        out = np.tile(np.asarray(FADED), (n, 1))
        if zone is not None:
            inside, meets = zone
            out[inside] = colors["ColorNonConforming"]
            out[meets] = colors["ColorRegular"]
        return out  # degenerate triangles keep their outline; a face colour would hide the zone
    elif mode == "Eta":
        out = np.tile(neutral, (n, 1))
        quads = ~np.isnan(flags.eta)
        out[quads] = eta_colors(flags.eta[quads])
    elif mode == "Plate":
        out = plate_colors(max(len(shell.plate_ids), 1))[flags.plate]
    else:
        out = np.tile(neutral, (n, 1))
        out[flags.regular] = colors["ColorRegular"]
        out[~flags.conforming] = colors["ColorNonConforming"]  # degenerate ones too: red
    if mode != "Conformity" or highlight:
        out[flags.degenerate] = colors["ColorDegenerate"]
    return out


class ViewProviderShipMeshResult(Stateless):
    """View provider proxy; the scene is rebuilt from the result's mesh, never pickled."""

    def __init__(self, vobj):
        vobj.Proxy = self
        self.setup(vobj)

    def setup(self, vobj):
        def add(kind, name, tooltip):
            if name not in vobj.PropertiesList:
                vobj.addProperty(kind, name, "ShipMesh", tooltip)
                return True
            return False

        if add("App::PropertyEnumeration", "ColorMode",
               "Conformity: non-conforming red, regular quads green; Eta: quad quality; "
               "Plate: one colour per plate; Fine zones: the elements in a fine-mesh zone green "
               "where they keep its rule (quads, angles 60 to 120 degrees, edges at most 1.15 "
               "sizes), red where not, the rest grey. Degenerate triangles stand out in every "
               "mode."):
            vobj.ColorMode = COLOR_MODES
            vobj.ColorMode = "Conformity"
        elif _enumeration(vobj, "ColorMode") != COLOR_MODES:
            # a file saved before a mode was added keeps its own list of modes: extend it
            current = str(vobj.ColorMode)
            vobj.ColorMode = COLOR_MODES
            vobj.ColorMode = current if current in COLOR_MODES else COLOR_MODES[0]
        if add("App::PropertyBool", "ShowElementEdges", "Draw the edges of every element"):
            vobj.ShowElementEdges = True
        if add("App::PropertyBool", "HighlightDegenerate",
               "Fade every element but the degenerate triangles"):
            vobj.HighlightDegenerate = False
        if add("App::PropertyFloat", "DegenerateLineWidth", "Width of degenerate outlines"):
            vobj.DegenerateLineWidth = 4.0

    # -- scene --------------------------------------------------------------------------------
    def attach(self, vobj):
        self.setup(vobj)
        self.ViewObject = vobj
        self.Object = vobj.Object
        self.face_rgb = np.zeros((0, 3))
        self.face_shade = np.zeros(0)
        self.root = coin.SoSeparator()
        self.coords = coin.SoCoordinate3()
        self.clip = coin.SoClipPlane()  # cuts away what hides the focused defect
        self.clip.on = False
        self.root.addChild(self.clip)
        self.root.addChild(self.coords)

        faces = coin.SoSeparator()
        offset = coin.SoPolygonOffset()  # faces behind their edges
        offset.factor = 1.0
        offset.units = 1.0
        binding = coin.SoMaterialBinding()
        binding.value = coin.SoMaterialBinding.PER_FACE
        unlit = coin.SoLightModel()
        unlit.model = coin.SoLightModel.BASE_COLOR
        self.material = coin.SoMaterial()
        self.faces = coin.SoIndexedFaceSet()
        for node in (offset, unlit, binding, self.material, self.faces):
            faces.addChild(node)
        self.root.addChild(faces)

        # element edges: hidden by the switch (ShowElementEdges), and by the level of detail
        # while elements are too small on screen for edges to show anything but black
        self.edge_switch = coin.SoSwitch()
        self.edge_lod = coin.SoLevelOfDetail()
        edges = coin.SoSeparator()
        self.edge_color, self.edges = self._line_group(edges, 1.0)
        self.edge_lod.addChild(edges)
        self.edge_lod.addChild(coin.SoSeparator())
        self.edge_switch.addChild(self.edge_lod)
        self.edge_switch.whichChild = 0
        self.root.addChild(self.edge_switch)
        beams = coin.SoSeparator()
        self.beam_color, self.beams = self._line_group(beams, 3.0)
        self.root.addChild(beams)
        focus = coin.SoSeparator()  # before the degenerate outlines: they stay on top
        self.focus_color, self.focus_lines = self._line_group(focus, 3.0)
        self.focus_color.rgb = (1.0, 0.6, 0.0)
        self.root.addChild(focus)
        degenerate = coin.SoSeparator()
        self.degenerate_color, self.degenerate_lines = self._line_group(degenerate, 4.0)
        self.degenerate_style = degenerate.getChild(2)
        self.root.addChild(degenerate)
        vobj.addDisplayMode(self.root, "Mesh")
        self.rebuild()

    @staticmethod
    def _line_group(parent, width):
        light = coin.SoLightModel()
        light.model = coin.SoLightModel.BASE_COLOR
        base = coin.SoBaseColor()
        style = coin.SoDrawStyle()
        style.lineWidth = width
        lines = coin.SoIndexedLineSet()
        for node in (light, base, style, lines):
            parent.addChild(node)
        return base, lines

    def rebuild(self):
        """Rebuild coordinates and every index array from the result's mesh."""
        obj = self.Object
        shell = app_result.mesh(obj)
        for field in (self.faces.coordIndex, self.edges.coordIndex, self.beams.coordIndex,
                      self.degenerate_lines.coordIndex, self.focus_lines.coordIndex):
            field.setNum(0)
        self.coords.point.setNum(0)
        self.face_rgb = np.zeros((0, 3))
        if shell is None:
            if obj.Mesh and getattr(self, "_retries", 0) < 20:
                # reopening: the included file is extracted after the properties are restored
                from .qt import QtCore

                self._retries = getattr(self, "_retries", 0) + 1
                QtCore.QTimer.singleShot(50, self._retry)
            return
        self._retries = 0
        self.face_shade = face_shade(shell)
        flags = app_result.classes(obj)
        _set(self.coords.point, shell.nodes.astype(np.float32))
        faces = _index_list(shell.quads) + _index_list(shell.triangles)
        _set(self.faces.coordIndex, faces)
        edges = _index_list(unique_edges(shell))
        _set(self.edges.coordIndex, edges)
        self.edge_lod.screenArea.setValue(EDGE_MIN_PIXELS * shell.n_shells)
        beams = _index_list(shell.beams)
        _set(self.beams.coordIndex, beams)
        degenerate = _index_list(element_edges(shell, np.flatnonzero(flags.degenerate)))
        _set(self.degenerate_lines.coordIndex, degenerate)
        self.recolor()

    def _retry(self):
        try:
            self.rebuild()
        except (ReferenceError, RuntimeError):  # the document was closed meanwhile
            pass

    def recolor(self):
        """Apply the colour mode and preferences (cheap: only the material changes)."""
        obj, vobj = self.Object, self.ViewObject
        shell = app_result.mesh(obj)
        colors = preferences.colors()
        self.edge_color.rgb = colors["ColorEdge"]
        self.beam_color.rgb = colors["ColorBeam"]
        self.degenerate_color.rgb = colors["ColorDegenerate"]
        self.degenerate_style.lineWidth = float(vobj.DegenerateLineWidth)
        self.edge_switch.whichChild = 0 if vobj.ShowElementEdges else -1
        if shell is None:
            return
        flags = app_result.classes(obj)
        mode = str(vobj.ColorMode)
        zone = None
        if mode == "Fine zones" and app_result.fine_zones(obj):
            zone = app_result.zone_flags(obj)
        self.face_rgb = face_colors(shell, flags, mode, colors, bool(vobj.HighlightDegenerate),
                                    zone)
        shaded = (self.face_rgb * self.face_shade[:, None]).astype(np.float32)
        _set(self.material.diffuseColor, shaded)

    def focus(self, element_indices, reveal=None):
        """Outline the given elements (the chosen defect) in orange; empty clears it.

        ``reveal`` = (point, direction): hide the part of this mesh in front of the plane
        through ``point`` facing ``direction`` (the view direction), so the defect is not
        covered by a deck above it. It lasts until the next focus.
        """
        shell = app_result.mesh(self.Object)
        _set(self.focus_lines.coordIndex, [])
        self.clip.on = False
        if shell is None or element_indices is None or len(element_indices) == 0:
            return
        lines = _index_list(element_edges(shell, element_indices))
        _set(self.focus_lines.coordIndex, lines)
        if reveal is not None:
            point, direction = (coin.SbVec3f(*[float(v) for v in x]) for x in reveal)
            self.clip.plane = coin.SbPlane(direction, point)
            self.clip.on = True

    def count_faces(self, rgb, tol=1e-3):
        """How many faces are drawn in colour ``rgb`` (before the baked shade)."""
        if len(self.face_rgb) == 0:
            return 0
        return int(np.count_nonzero(np.all(np.abs(self.face_rgb - np.asarray(rgb)) < tol,
                                           axis=1)))

    # -- FreeCAD view provider interface --------------------------------------------------------
    def getDisplayModes(self, vobj):
        return ["Mesh"]

    def getDefaultDisplayMode(self):
        return "Mesh"

    def setDisplayMode(self, mode):
        return mode

    def updateData(self, obj, prop):
        if prop == "Mesh" and hasattr(self, "root"):
            self.rebuild()
        elif prop == "FineZones" and hasattr(self, "root"):
            self.recolor()
        elif prop == "OutOfDate" and hasattr(self, "ViewObject"):
            self.ViewObject.signalChangeIcon()

    def onChanged(self, vobj, prop):
        if not hasattr(self, "root"):
            return
        if prop in ("ColorMode", "HighlightDegenerate", "ShowElementEdges",
                    "DegenerateLineWidth"):
            self.recolor()
        if prop == "ColorMode" and str(vobj.ColorMode) == "Fine zones":
            say_zones(vobj.Object)

    def getIcon(self):
        obj = getattr(self, "Object", None)
        if obj is not None and getattr(obj, "OutOfDate", False):
            return resources.icon("ShipMesh_ResultOutOfDate")
        return resources.icon("ShipMesh_Result")

    def setupContextMenu(self, vobj, menu):
        from .qt import QtGui

        def action(text, slot, icon=None):
            act = QtGui.QAction(text, menu)
            if icon:
                act.setIcon(QtGui.QIcon(resources.icon(icon)))
            act.triggered.connect(slot)
            menu.addAction(act)

        action("Open report", lambda: open_report(vobj.Object), "ShipMesh_OpenReport")
        action("Next defect", lambda: FreeCADGui.runCommand("ShipMesh_NextDefect"),
               "ShipMesh_NextDefect")
        action("Show the whole mesh", lambda: self._whole_mesh(vobj))
        for mode in COLOR_MODES:
            action("Colour by {}".format(mode.lower()),
                   lambda checked=False, m=mode: setattr(vobj, "ColorMode", m))

    def _whole_mesh(self, vobj):
        from . import defects

        defects.clear(vobj.Object)
        FreeCADGui.SendMsgToActiveView("ViewFit")

    def doubleClicked(self, vobj):
        open_report(vobj.Object)
        return True



def _enumeration(vobj, name):
    """The choices of the enumeration property ``name`` (FreeCAD 0.20 and 1.x); COLOR_MODES
    where this FreeCAD cannot say, so the property is left as it is."""
    try:
        return list(vobj.getEnumerationsOfProperty(name))
    except (AttributeError, TypeError):
        return list(COLOR_MODES)


def say_zones(obj):
    """Say on the console what the Fine zones mode shows: the zones' counts, or that the
    result has no zone (every element grey). Returns the line."""
    if app_result.mesh(obj) is None:
        return ""
    text = app_result.zone_summary(obj)
    if text:
        FreeCAD.Console.PrintMessage("ShipMesh: {}: {} (green: quads within 60 to 120 "
                                     "degrees, edges at most 1.15 sizes; red: not)\n".format(
                                         obj.Label, text))
    else:
        text = "{} has no fine-mesh zones: every element is grey".format(obj.Label)
        FreeCAD.Console.PrintWarning("ShipMesh: {}\n".format(text))
    return text


def open_report(obj):
    """Open the result's report.html in the system browser (QDesktopServices), and say where
    the file is: on the console always, in a message when no browser takes it."""
    from .qt import QtCore, QtGui, QtWidgets

    path = getattr(obj, "ReportHtml", "")
    if not path:
        FreeCAD.Console.PrintWarning("ShipMesh: {} has no report.html\n".format(obj.Label))
        return False
    FreeCAD.Console.PrintMessage("ShipMesh: report of {}: {}\n".format(obj.Label, path))
    if QtGui.QDesktopServices.openUrl(QtCore.QUrl.fromLocalFile(path)):
        return True
    QtWidgets.QMessageBox.information(
        FreeCADGui.getMainWindow(), "ShipMesh report",
        "No web browser opened the report of {}. It is at:\n{}".format(obj.Label, path))
    return False


def zoom_to(centre, radius, view=None, normal=None):
    """Fit the 3D view to the sphere (centre, radius), camera placement only, FreeCAD 0.20 and
    1.x alike (0.20 has no viewBoundBox). With ``normal`` (of the plate there), look straight
    at the plate from the side nearer the current view. Returns the view direction."""
    view = view or FreeCADGui.ActiveDocument.ActiveView
    camera = view.getCameraNode()
    if normal is not None and np.linalg.norm(normal) > 0:
        camera.orientation.setValue(_facing(camera, np.asarray(normal, dtype=float)))
    half = max(float(radius), 1e-3) / math.sqrt(3.0)  # the box whose bounding sphere it is
    c = [float(v) for v in centre]
    box = coin.SbBox3f(c[0] - half, c[1] - half, c[2] - half, c[0] + half, c[1] + half,
                       c[2] + half)
    width, height = view.getSize()
    camera.viewBoundingBox(box, float(width) / max(float(height), 1.0), 1.0)
    _reach_whole_scene(view, camera, coin.SbVec3f(*c))
    view.redraw()
    return np.array(_direction(camera).getValue())


def _direction(camera):
    return camera.orientation.getValue().multVec(coin.SbVec3f(0.0, 0.0, -1.0))


def _facing(camera, normal):
    """Camera orientation looking along -normal or +normal (whichever is nearer the current
    direction), world z up unless the plate is horizontal (then y)."""
    forward = normal / np.linalg.norm(normal)
    if np.dot(forward, _direction(camera).getValue()) < 0:
        forward = -forward
    up = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    up = up - np.dot(up, forward) * forward
    up /= np.linalg.norm(up)
    back = -forward  # the camera looks down its -z
    right = np.cross(up, back)
    m = FreeCAD.Matrix(right[0], up[0], back[0], 0.0, right[1], up[1], back[1], 0.0,
                       right[2], up[2], back[2], 0.0, 0.0, 0.0, 0.0, 1.0)
    q = FreeCAD.Rotation(m).Q
    return coin.SbRotation(q[0], q[1], q[2], q[3])


def _reach_whole_scene(view, camera, target):
    """viewBoundingBox sets the clipping planes around the small box, which cuts the model in
    front of and behind it (saveImage keeps them). Step an orthographic camera back and open
    the planes so the whole scene is between them, with the same picture."""
    width, height = view.getSize()
    action = coin.SoGetBoundingBoxAction(coin.SbViewportRegion(int(width), int(height)))
    action.apply(view.getSceneGraph())
    scene = action.getBoundingBox()
    if scene.isEmpty():
        return
    reach = max(scene.getSize().length(), 1.0) + (scene.getCenter() - target).length()
    if camera.isOfType(coin.SoOrthographicCamera.getClassTypeId()):
        camera.position.setValue(target - _direction(camera) * reach)
        camera.focalDistance.setValue(reach)
        camera.nearDistance.setValue(reach * 1e-3)
        camera.farDistance.setValue(2.0 * reach)
    else:
        focal = camera.focalDistance.getValue()
        camera.nearDistance.setValue(max(focal * 1e-3, 1e-3))
        camera.farDistance.setValue(focal + reach)
