"""The refined structure: what geometry refinement hands to the mesher, as plain data.

The BREP holds one compound whose faces, edges and vertices conform (shared where they meet). The
tables say, for each face of that compound in BREP order, the plate it came from, and for each edge
the rod it lies on (or that it is a virtual stiffener, a web strip line or a plain boundary).
Centroids and sizes let the mesher check that its own import enumerated the same entities.
"""

import dataclasses

import numpy as np


@dataclasses.dataclass
class RefinedStructure:
    brep: str  # BREP text of the fused compound
    face_plate: list  # plate id per face, BREP order
    face_centroids: np.ndarray  # (F, 3)
    face_areas: np.ndarray  # (F,)
    edge_rod: list  # rod id or None per edge, BREP order
    edge_role: list  # "rod" | "virtual" | "strip" | "boundary" per edge
    edge_centroids: np.ndarray  # (E, 3)
    edge_lengths: np.ndarray  # (E,)
    plate_kind: dict  # plate id -> kind
    plate_thickness: dict  # plate id -> thickness or None
    rod_kind: dict  # rod id -> kind
    response_points: dict  # id -> (3,) coordinates, each a vertex of the compound
    min_size: float  # mm, element size bounds from the sizing of DOMAIN.md
    max_size: float
    tolerance: float
    report: dict = dataclasses.field(default_factory=dict)
    plate_normal: dict = dataclasses.field(default_factory=dict)  # plate id -> unit normal (3,)
    split_webs: set = dataclasses.field(default_factory=set)  # webs split into strips here
    fine_zones: list = dataclasses.field(default_factory=list)  # core.zone_boxes.ZoneBox

    def __post_init__(self):
        self.face_centroids = np.asarray(self.face_centroids, dtype=float).reshape(-1, 3)
        self.face_areas = np.asarray(self.face_areas, dtype=float).reshape(-1)
        self.edge_centroids = np.asarray(self.edge_centroids, dtype=float).reshape(-1, 3)
        self.edge_lengths = np.asarray(self.edge_lengths, dtype=float).reshape(-1)
