"""Type stubs for the native module voxrad._voxrad (checked by tests/test_stubs.py)."""

import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, final

import numpy as np
import numpy.typing as npt

__version__: str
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
    "_panic",
    "builtin_scenes",
    "load",
    "to_srgb8",
]

_Vec3 = Sequence[float] | npt.ArrayLike
_Colour = float | Sequence[float] | npt.ArrayLike
_Path = str | os.PathLike[str]
_MaterialRef = Material | str | int
_Field = Literal["radiosity", "irradiance", "normals"]
_Look = Literal["smooth", "voxels"]
_ToneMap = Literal["clamp", "reinhard", "aces"]

class Cancelled(Exception):
    """A solve stopped by its CancelToken."""

@final
class Material:
    def __new__(cls, name: str, reflectance: _Colour, emission: _Colour | None = None) -> Material: ...
    @property
    def name(self) -> str: ...
    @property
    def reflectance(self) -> tuple[float, float, float]: ...
    @property
    def emission(self) -> tuple[float, float, float]: ...

@final
class Sky:
    def __new__(
        cls,
        radiance: _Colour | None = None,
        *,
        zenith: _Colour | None = None,
        horizon: _Colour | None = None,
        up: _Vec3 | None = None,
    ) -> Sky: ...
    @property
    def zenith(self) -> tuple[float, float, float]: ...
    @property
    def horizon(self) -> tuple[float, float, float]: ...
    @property
    def up(self) -> tuple[float, float, float]: ...

@final
class Sun:
    def __new__(cls, direction: _Vec3, irradiance: _Colour) -> Sun: ...
    @property
    def direction(self) -> tuple[float, float, float]: ...
    @property
    def irradiance(self) -> tuple[float, float, float]: ...

@final
class Camera:
    def __new__(
        cls,
        position: _Vec3,
        look_at: _Vec3,
        *,
        up: _Vec3 | None = None,
        fov: float = 40.0,
        width: int = 512,
        height: int = 512,
    ) -> Camera: ...
    @property
    def position(self) -> tuple[float, float, float]: ...
    @property
    def look_at(self) -> tuple[float, float, float]: ...
    @property
    def up(self) -> tuple[float, float, float]: ...
    @property
    def fov(self) -> float: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...

@final
class CancelToken:
    def __new__(cls) -> CancelToken: ...
    def cancel(self) -> None: ...
    @property
    def cancelled(self) -> bool: ...

@final
class Scene:
    def __new__(cls, name: str = "scene") -> Scene: ...
    @staticmethod
    def load(
        path_or_builtin: _Path,
        *,
        resolution: int | None = None,
        directions: int | None = None,
        bounces: int | None = None,
        conserve: bool | None = None,
    ) -> Scene: ...
    @staticmethod
    def from_toml(text: str, path: _Path | None = None) -> Scene: ...
    @staticmethod
    def from_triangles(
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        material: _MaterialRef,
        *,
        two_sided: bool = False,
        name: str = "triangles",
    ) -> Scene: ...
    @staticmethod
    def from_labels(
        volume: npt.ArrayLike,
        materials: Mapping[int, _MaterialRef],
        *,
        voxel_size: float = 1.0,
        origin: _Vec3 | None = None,
        name: str = "labels",
    ) -> Scene: ...
    def add_material(self, material: Material) -> int: ...
    def add_triangle(self, corners: npt.ArrayLike, material: _MaterialRef, *, two_sided: bool = False) -> None: ...
    def add_quad(self, corners: npt.ArrayLike, material: _MaterialRef, *, two_sided: bool = False) -> None: ...
    def add_box(self, min: _Vec3, max: _Vec3, material: _MaterialRef) -> None: ...
    def add_mesh(
        self, vertices: npt.ArrayLike, faces: npt.ArrayLike, material: _MaterialRef, *, two_sided: bool = False
    ) -> int: ...
    def add_labels(
        self,
        volume: npt.ArrayLike,
        materials: Mapping[int, _MaterialRef],
        *,
        voxel_size: float = 1.0,
        origin: _Vec3 | None = None,
    ) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def materials(self) -> list[Material]: ...
    @property
    def triangle_count(self) -> int: ...
    @property
    def solid_count(self) -> int: ...
    @property
    def bounds(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def resolution(self) -> int: ...
    @resolution.setter
    def resolution(self, value: int) -> None: ...
    @property
    def directions(self) -> int: ...
    @directions.setter
    def directions(self, value: int) -> None: ...
    @property
    def bounces(self) -> int: ...
    @bounces.setter
    def bounces(self, value: int) -> None: ...
    @property
    def conserve(self) -> bool: ...
    @conserve.setter
    def conserve(self, value: bool) -> None: ...
    @property
    def sky(self) -> Sky | None: ...
    @sky.setter
    def sky(self, sky: Sky | None) -> None: ...
    @property
    def sun(self) -> Sun | None: ...
    @sun.setter
    def sun(self, sun: Sun | None) -> None: ...
    @property
    def camera(self) -> Camera: ...
    @camera.setter
    def camera(self, camera: Camera | None) -> None: ...
    def solve(
        self,
        *,
        resolution: int | None = None,
        directions: int | None = None,
        bounces: int | None = None,
        tolerance: float | None = None,
        conserve: bool | None = None,
        remainder: bool = False,
        scheme: Literal["direct", "plain"] = "direct",
        shadow_rays: int = 64,
        threads: int | None = None,
        progress: Callable[[int, float], object] | None = None,
        checkpoint: _Path | None = None,
        resume: _Path | None = None,
        cancel: CancelToken | None = None,
        max_memory: int | str | None = None,
        max_voxels: int | None = None,
        light_groups: bool = False,
        ambient_occlusion: bool = False,
        ao_distance: float | None = None,
        comm: object | None = None,
        later_directions: int | None = None,
    ) -> Solution: ...

@final
class Solution:
    @property
    def positions(self) -> npt.NDArray[np.float32]: ...
    @property
    def normals(self) -> npt.NDArray[np.float32]: ...
    @property
    def radiosity(self) -> npt.NDArray[np.float32]: ...
    @property
    def irradiance(self) -> npt.NDArray[np.float32]: ...
    @property
    def voxel_side(self) -> npt.NDArray[np.uint32]: ...
    @property
    def material(self) -> npt.NDArray[np.uint32]: ...
    @property
    def area(self) -> npt.NDArray[np.float32]: ...
    @property
    def light_groups(self) -> list[str]: ...
    def relight(
        self,
        *,
        scale: dict[str, float] | None = None,
        tint: dict[str, tuple[float, float, float]] | None = None,
        off: list[str] | None = None,
    ) -> Solution: ...
    @property
    def group_radiosity(self) -> npt.NDArray[np.float32]: ...
    def __len__(self) -> int: ...
    @property
    def voxel_count(self) -> int: ...
    @property
    def bounces(self) -> int: ...
    @property
    def directions(self) -> int: ...
    @property
    def later_directions(self) -> int | None: ...
    @property
    def dims(self) -> tuple[int, int, int]: ...
    @property
    def origin(self) -> tuple[float, float, float]: ...
    @property
    def voxel_size(self) -> float: ...
    @property
    def scene(self) -> Scene: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def stats(self) -> dict[str, Any]: ...
    def dense(self, field: _Field = "radiosity", side: int = 0) -> npt.NDArray[np.float32]: ...
    def render(
        self,
        camera: Camera | None = None,
        *,
        width: int | None = None,
        height: int | None = None,
        look: _Look | None = None,
        samples: int = ...,
        tone_map: _ToneMap | None = None,
        exposure: float | None = None,
        false_color: bool = False,
        log_scale: bool = False,
        scale_max: float | None = None,
    ) -> npt.NDArray[np.float32]: ...
    def save(
        self,
        path: _Path,
        *,
        baked: bool = False,
        ascii: bool = False,
        exposure: float = 0.0,
        tone_map: _ToneMap = "clamp",
        camera: Camera | None = None,
        width: int | None = None,
        height: int | None = None,
        look: _Look | None = None,
        samples: int = ...,
        false_color: bool = False,
        log_scale: bool = False,
        scale_max: float | None = None,
    ) -> None: ...
    def probes(
        self, points: npt.ArrayLike, normals: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def to_pyvista(self) -> Any: ...

def load(
    path_or_builtin: _Path,
    *,
    resolution: int | None = None,
    directions: int | None = None,
    bounces: int | None = None,
    conserve: bool | None = None,
) -> Scene: ...
def builtin_scenes() -> list[tuple[str, str]]: ...
def to_srgb8(image: npt.ArrayLike, *, exposure: float = 0.0, tone_map: _ToneMap = "clamp") -> npt.NDArray[np.uint8]: ...
def _panic(message: str) -> None: ...
