"""proxygrid: physically based elastic deformation of any triangle mesh on a virtual (u,v) proxy grid.

The affected vertices of a mesh are flattened onto a regular (u,v) grid, the dynamic fourth-order PDE
``b q_uuuu + c q_uuvv + d q_vvvv + rho q_tt + eta q_t = f`` is solved there by finite differences
(package ``solver``), and the displacements come back to the vertices by barycentric interpolation
(package ``transfer``). Importing proxygrid loads numpy and scipy only; trimesh loads with meshes,
pyvista and vtk only when something renders.
"""

from ._errors import MeshError, ProxygridError, ProxygridMemoryError, ProxygridWarning, SceneError
from .deform import DeformReport, deform
from .io.mesh import Mesh
from .io.files import load_mesh, save_mesh
from .model import Force, Material
from .scene.scene import Frame, Scene
from .scene.scenefile import SceneFile, load_scene
from .farm.sweep import sweep

__all__ = [
    "DeformReport",
    "Force",
    "Frame",
    "Material",
    "Mesh",
    "MeshError",
    "ProxygridError",
    "ProxygridMemoryError",
    "ProxygridWarning",
    "Scene",
    "SceneError",
    "SceneFile",
    "deform",
    "load_mesh",
    "load_scene",
    "save_mesh",
    "sweep",
]
