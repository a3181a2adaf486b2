import os
from typing import Any, Dict, Optional, Union

import numpy as np

__version__: str

PathLike = Union[str, os.PathLike[str]]

class InputError(ValueError):
    file: str
    field: str
    message: str
    def __init__(self, text: str, file: str = ..., field: str = ..., message: str = ...) -> None: ...

class Camera:
    K: np.ndarray
    R: np.ndarray
    t: np.ndarray
    image_size: tuple

class Scene:
    path: str
    camera: Camera
    marker: Dict[str, Any]
    object: Dict[str, Any]
    mask: str
    masks: Dict[str, str]
    truth: Optional[Dict[str, Any]]
    pose: Dict[str, Any]
    @staticmethod
    def load(path: PathLike) -> Scene: ...

def estimate(
    scene: Union[PathLike, Scene],
    *,
    mask: Union[None, PathLike, np.ndarray] = ...,
    method: Optional[str] = ...,
    preset: Optional[str] = ...,
    alpha_deg: Optional[float] = ...,
    r: Optional[int] = ...,
    s: Optional[int] = ...,
    m: Optional[int] = ...,
    n: Optional[int] = ...,
    scorer: str = ...,
    mask_polarity: Optional[str] = ...,
) -> Dict[str, Any]: ...
def pose(scene: Union[PathLike, Scene]) -> Dict[str, Any]: ...
def visible_shadow(scene: Union[PathLike, Scene], light: Any) -> np.ndarray: ...
