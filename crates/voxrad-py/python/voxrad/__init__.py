"""voxrad: global diffuse illumination of voxel scenes by discrete radiosity.

Load a scene (``voxrad.load("cornell")``, ``Scene.from_toml``), or build one from arrays
(``Scene.from_triangles``, ``Scene.from_labels``), solve it with the GIL released
(``scene.solve(...)``), and read the result as NumPy arrays that borrow the solution's
memory (``Solution.radiosity`` and the like). See docs/python.md.
"""

from voxrad._voxrad import (
    Camera,
    Cancelled,
    CancelToken,
    Material,
    Scene,
    Sky,
    Solution,
    Sun,
    __version__,
    builtin_scenes,
    load,
    to_srgb8,
)

__all__ = [
    "Camera",
    "CancelToken",
    "Cancelled",
    "Material",
    "Scene",
    "Sky",
    "Solution",
    "Sun",
    "__version__",
    "builtin_scenes",
    "load",
    "to_srgb8",
]
