"""glTF 2.0 loading (.gltf and .glb) into the CPU scene model, SceneData."""

from himalaya.scene.gltf.errors import SceneError
from himalaya.scene.gltf.extensions import SUPPORTED as SUPPORTED_EXTENSIONS
from himalaya.scene.gltf.loader import load_gltf

__all__ = ["SUPPORTED_EXTENSIONS", "SceneError", "load_gltf"]
