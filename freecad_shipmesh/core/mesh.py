"""The shell-and-beam mesh as plain numpy arrays: what the mesher makes and every consumer reads.

Element connectivity indexes rows of ``nodes`` (0-based). Each shell element carries the index of
its plate in ``plate_ids``; each beam the index of its rod in ``rod_ids``. Kinds and thicknesses
live per plate, so a per-element value is one fancy-index away (``plate_thickness[quad_plate]``).
"""

import dataclasses
import json

import numpy as np


def retagged(conn, old, new):
    """`conn` (node tags) with each tag found in `old` (sorted) replaced by the tag of `new`
    beside it, the others kept: how a face's mesh moves onto other node tags (a congruent
    copy's boundary, an outline's replayed nodes, the extracted mesh's numbering)."""
    if not len(old):
        return conn
    pos = np.clip(np.searchsorted(old, conn), 0, len(old) - 1)
    return np.where(old[pos] == conn, new[pos], conn)


def _int_array(values, width):
    return np.asarray(values, dtype=np.int64).reshape(-1, width)


@dataclasses.dataclass
class ShellMesh:
    """A first-order shell mesh (quads and triangles) with beams sharing its nodes."""

    nodes: np.ndarray  # (N, 3) float64, mm
    quads: np.ndarray  # (Q, 4) int64 node indices, counter-clockwise about the plate normal
    triangles: np.ndarray  # (T, 3) int64
    beams: np.ndarray  # (B, 2) int64
    quad_plate: np.ndarray  # (Q,) int64 index into plate_ids
    triangle_plate: np.ndarray  # (T,) int64
    beam_rod: np.ndarray  # (B,) int64 index into rod_ids
    plate_ids: list  # str ids of the element dictionary's plates
    plate_kind: list  # "plate" | "web" | "flange", one per plate_ids entry
    plate_thickness: np.ndarray  # (P,) float64 mm; NaN where the dictionary gave none
    rod_ids: list  # str ids of the dictionary's rods
    rod_kind: list  # "stiffener" | "edge", one per rod_ids entry
    curve_edges: np.ndarray = None  # (C, 2) int64 the 1D mesh of every geometric curve
    node_tags: np.ndarray = None  # (N,) int64 original Gmsh node tags (for traceability)
    response_nodes: dict = dataclasses.field(default_factory=dict)  # point id -> node index
    quad_sicn: np.ndarray = None  # (Q,) Gmsh's SICN per quad, when the mesher measured it
    triangle_sicn: np.ndarray = None  # (T,)

    def __post_init__(self):
        self.nodes = np.asarray(self.nodes, dtype=np.float64).reshape(-1, 3)
        self.quads = _int_array(self.quads, 4)
        self.triangles = _int_array(self.triangles, 3)
        self.beams = _int_array(self.beams, 2)
        self.quad_plate = np.asarray(self.quad_plate, dtype=np.int64).reshape(-1)
        self.triangle_plate = np.asarray(self.triangle_plate, dtype=np.int64).reshape(-1)
        self.beam_rod = np.asarray(self.beam_rod, dtype=np.int64).reshape(-1)
        self.plate_thickness = np.asarray(self.plate_thickness, dtype=np.float64).reshape(-1)
        if self.curve_edges is None:
            self.curve_edges = np.zeros((0, 2), dtype=np.int64)
        self.curve_edges = _int_array(self.curve_edges, 2)
        if self.node_tags is None:
            self.node_tags = np.arange(1, len(self.nodes) + 1, dtype=np.int64)
        self.node_tags = np.asarray(self.node_tags, dtype=np.int64).reshape(-1)

    @property
    def n_shells(self):
        return len(self.quads) + len(self.triangles)

    def quad_thickness(self):
        return self.plate_thickness[self.quad_plate]

    def triangle_thickness(self):
        return self.plate_thickness[self.triangle_plate]

    def save_npz(self, path):
        """Save losslessly (numpy arrays plus a JSON header for the id tables)."""
        header = {
            "plate_ids": list(self.plate_ids),
            "plate_kind": list(self.plate_kind),
            "rod_ids": list(self.rod_ids),
            "rod_kind": list(self.rod_kind),
            "response_nodes": {k: int(v) for k, v in self.response_nodes.items()},
        }
        arrays = {
            "nodes": self.nodes,
            "quads": self.quads,
            "triangles": self.triangles,
            "beams": self.beams,
            "quad_plate": self.quad_plate,
            "triangle_plate": self.triangle_plate,
            "beam_rod": self.beam_rod,
            "plate_thickness": self.plate_thickness,
            "node_tags": self.node_tags,
            "curve_edges": self.curve_edges,
            "header": np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8),
        }
        if self.quad_sicn is not None:
            arrays["quad_sicn"] = self.quad_sicn
            arrays["triangle_sicn"] = self.triangle_sicn
        np.savez_compressed(path, **arrays)

    @classmethod
    def load_npz(cls, path):
        with np.load(path) as data:
            header = json.loads(bytes(data["header"]).decode("utf-8"))
            sicn = "quad_sicn" in data
            return cls(
                nodes=data["nodes"],
                quads=data["quads"],
                triangles=data["triangles"],
                beams=data["beams"],
                quad_plate=data["quad_plate"],
                triangle_plate=data["triangle_plate"],
                beam_rod=data["beam_rod"],
                plate_ids=header["plate_ids"],
                plate_kind=header["plate_kind"],
                plate_thickness=data["plate_thickness"],
                rod_ids=header["rod_ids"],
                rod_kind=header["rod_kind"],
                node_tags=data["node_tags"],
                curve_edges=data["curve_edges"],
                response_nodes=header["response_nodes"],
                quad_sicn=data["quad_sicn"] if sicn else None,
                triangle_sicn=data["triangle_sicn"] if sicn else None,
            )
