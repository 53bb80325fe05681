"""Stage 1: scene files in, a validated, immutable :class:`Scene` out.

:mod:`~compare.scene.schema` (the file format's schema and messages),
:mod:`~compare.scene.model` (the records), :mod:`~compare.scene.load`
(parsing and cross-field checks), :mod:`~compare.scene.assets` (what
Mitsuba's own loaders accept: mesh files, conductor names),
:mod:`~compare.scene.emitters` (area-light geometry). The names below are the
stage's public face.
"""

from compare.scene.load import LoadOptions, load_scene, parse_scene, read_document
from compare.scene.model import (
    AmbientLight,
    AreaLight,
    Camera,
    DirectionalLight,
    Material,
    PointLight,
    RenderSettings,
    Scene,
    Shape,
    SpotLight,
    rotation_matrix,
    transform_matrix,
)
from compare.scene.schema import LIGHT_TYPES, SCHEMA, SHAPE_TYPES, SceneError, field_path

__all__ = [
    "load_scene",
    "parse_scene",
    "read_document",
    "LoadOptions",
    "AmbientLight",
    "AreaLight",
    "Camera",
    "DirectionalLight",
    "Material",
    "PointLight",
    "SpotLight",
    "RenderSettings",
    "Scene",
    "Shape",
    "rotation_matrix",
    "transform_matrix",
    "LIGHT_TYPES",
    "SCHEMA",
    "SHAPE_TYPES",
    "SceneError",
    "field_path",
]
