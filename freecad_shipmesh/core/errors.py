"""The pipeline's own failures, importable without Gmsh or numpy (the headless run's main
process never loads Gmsh: it meshes in a process of its own)."""


class MeshingError(RuntimeError):
    """Gmsh failed; the message says where (surface and plate)."""
