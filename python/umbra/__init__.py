"""umbra: recover the main directional light of a scene from one camera frame showing a
fiducial marker, a known virtual object standing on it, and a 2-D shadow mask of that object.

The functions return plain data: ``estimate`` the dict of ``umbra estimate --json`` (the same
keys and values, but ``seconds``), ``pose`` the dict of ``umbra pose --json``. Bad input raises
:class:`InputError` (a ``ValueError``) naming the file and the field. A search runs with the
GIL released, and Ctrl-C (KeyboardInterrupt) cancels it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Union

import numpy as np

from . import _umbra

__all__ = ["estimate", "pose", "visible_shadow", "Scene", "InputError", "__version__"]
__version__: str = _umbra.__version__

PathLike = Union[str, "os.PathLike[str]"]


class InputError(ValueError):
    """Bad input: ``file`` and ``field`` say where, ``message`` what is wrong."""

    def __init__(self, text: str, file: str = "", field: str = "", message: str = ""):
        super().__init__(text)
        self.file = file
        self.field = field
        self.message = message or text


def _call(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except _umbra.InputError as e:
        raise InputError(*e.args) from None


@dataclass(frozen=True)
class Camera:
    """The camera in the scene's pixels: K (3 × 3), R and t (marker → camera), image size."""

    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_size: tuple


@dataclass(frozen=True)
class Scene:
    """A scene file as umbra reads it, the camera pose resolved as the command line resolves it
    (from the file, the clicked corners, or the marker detected in the frame)."""

    path: str
    camera: Camera
    marker: Dict[str, Any]
    object: Dict[str, Any]
    mask: str
    masks: Dict[str, str]
    truth: Optional[Dict[str, Any]]
    pose: Dict[str, Any] = field(default_factory=dict)

    @staticmethod
    def load(path: PathLike) -> "Scene":
        """Reads and checks a scene file; raises InputError naming the file and the field."""
        d = json.loads(_call(_umbra.scene_json, os.fspath(path)))
        c = d["camera"]
        camera = Camera(
            K=np.array(c["K"], dtype=float),
            R=np.array(c["R"], dtype=float),
            t=np.array(c["t"], dtype=float),
            image_size=tuple(c["image_size"]),
        )
        return Scene(
            path=d["path"],
            camera=camera,
            marker=d["marker"],
            object=d["object"],
            mask=d["mask"],
            masks=dict(d["masks"]),
            truth=d["truth"],
            pose=d["pose"],
        )


def _scene_path(scene: Union[PathLike, Scene]) -> str:
    return scene.path if isinstance(scene, Scene) else os.fspath(scene)


def _mask_to_u8(mask: np.ndarray) -> np.ndarray:
    """A mask array as the 8-bit gray a mask file gives: bool and uint8 as they are (True = 255),
    uint16 as a 16-bit file is read, floats in [0, 1] as a confidence."""
    a = np.asarray(mask)
    if a.ndim != 2:
        raise InputError(f"mask: must be a 2-D array (height, width), got shape {a.shape}", "mask", "mask")
    if a.dtype == np.bool_:
        out = a.astype(np.uint8) * 255
    elif a.dtype == np.uint8:
        out = a
    elif a.dtype == np.uint16:
        out = np.round(a.astype(np.float64) / 257.0).astype(np.uint8)
    elif np.issubdtype(a.dtype, np.floating):
        if not np.all(np.isfinite(a)) or a.min(initial=0.0) < 0.0 or a.max(initial=0.0) > 1.0:
            raise InputError("mask: a float mask must hold confidences in [0, 1]", "mask", "mask")
        out = np.round(a * 255.0).astype(np.uint8)
    else:
        raise InputError(f"mask: unsupported dtype {a.dtype} (bool, uint8, uint16 or float)", "mask", "mask")
    return np.ascontiguousarray(out)


def estimate(
    scene: Union[PathLike, Scene],
    *,
    mask: Union[None, PathLike, np.ndarray] = None,
    method: Optional[str] = None,
    preset: Optional[str] = None,
    alpha_deg: Optional[float] = None,
    r: Optional[int] = None,
    s: Optional[int] = None,
    m: Optional[int] = None,
    n: Optional[int] = None,
    scorer: str = "cpu",
    mask_polarity: Optional[str] = None,
) -> Dict[str, Any]:
    """Estimates the light of one scene.

    ``mask`` is None (the scene's mask), a name from ``[inputs.masks]``, a path, or a 2-D numpy
    array of the mask's size (bool or uint8 as a mask file's pixels, uint16 as a 16-bit file's,
    float in [0, 1] as a confidence). ``method=None`` follows the scene's ``[search]`` (umbra's
    method by default); ``preset``, ``alpha_deg``, ``r``, ``s``, ``m``, ``n`` belong to the
    thesis's method. Returns the result file of ``umbra estimate --json`` as a dict (``mask`` is
    ``"<array>"`` for an array).
    """
    path = _scene_path(scene)
    mask_name = None
    array = None
    if isinstance(mask, np.ndarray):
        array = _mask_to_u8(mask)
    elif mask is not None:
        mask_name = os.fspath(mask)
    text = _call(
        _umbra.estimate_json,
        path,
        mask_name,
        array,
        method,
        preset,
        alpha_deg,
        r,
        s,
        m,
        n,
        scorer,
        mask_polarity,
    )
    return json.loads(text)


def pose(scene: Union[PathLike, Scene]) -> Dict[str, Any]:
    """The camera pose from the scene's marker: the dict of ``umbra pose --json``."""
    return json.loads(_call(_umbra.pose_json, _scene_path(scene)))


def visible_shadow(scene: Union[PathLike, Scene], light) -> np.ndarray:
    """The visible shadow S(v) of ``light`` (marker frame, toward the light) as a boolean array
    of the scene camera's image size (height, width): what umbra compares with the mask."""
    data, width, height = _call(_umbra.visible_shadow, _scene_path(scene), [float(x) for x in light])
    return np.frombuffer(bytes(data), dtype=np.uint8).reshape(height, width).astype(bool)
