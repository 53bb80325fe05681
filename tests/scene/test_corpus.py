"""A foreign corpus: real scene files nobody here wrote (issue 21, item 6).

The files are ``examples/foreign/mitsuba_data/`` (Mitsuba 3's data
repository, its layout kept: ``docs/scenes``, ``scenes``, ``tests/scenes``
and the ``common`` meshes and textures they share) and
``examples/foreign/tinyobjloader/models/`` (tinyobjloader's OBJ/MTL models);
``examples/foreign/SOURCES.md`` names each one's repository, path, commit
and licence. Every file is copied byte for byte.

Per file, recorded in the tables below:

* ``check`` (``--allow-outside``: the docs scenes reach ``../../common``;
  ``--approximate`` where the file needs it) exits 0, or exits 2 with a
  message naming the refused feature (:class:`Refused`: the substring the
  message must hold, and the feature it is counted under).
* Accepted Mitsuba XML files: rung R3 of the imported file equals Mitsuba's
  own ``mi.load_file`` render within noise, both through the project's
  :func:`~compare.render.passes.run_moment` at an independent seed, judged by
  ``validate``'s Welch test (as ``tests/scene/test_import_xml_render.py``).
  Both sides read a copy of the corpus rewritten in three ways
  (:func:`_rewrite`): a film ``WIDTH`` pixels wide (the file's aspect kept),
  a box reconstruction filter (what ``--approximate`` makes of a gaussian
  one, and Mitsuba's default is gaussian), and every area light's surface
  black (what ``--approximate`` makes of a luminaire that also reflects).
  The copy then needs no approximation, so R3 reads it exactly; a wrong
  import (the first light 1.5x as bright) must fail the same test.
  Files whose approximation is no such rewrite (a projected texture, a
  ``mesh_attribute`` texture) only run ``compare --quality tiny`` to exit 0.
* Accepted OBJ files: Mitsuba cannot load an OBJ + MTL as a scene, so there
  is no render of Mitsuba's own to compare with; ``check`` exits 0 and one
  of them (``cornell_box.obj``) runs ``compare --quality tiny``.

Some rows of the refusal tables are importer bugs, not features (their
``feature`` is the bug's name, :data:`NAMED_IOR_BUG`): the rows record
today's message, and must change when the bug is fixed.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import io
import re
import shutil
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from compare import backend, cli
from compare.analysis.validation import (
    independent_seed,
    independent_test,
)
from compare.render.compile import compile_scene
from compare.render.integrators import mitsuba_integrator
from compare.render.passes import run_moment
from compare.scene.load import LoadOptions, load_scene

ROOT = Path(__file__).resolve().parents[2] / "examples" / "foreign"
MITSUBA_DATA = ROOT / "mitsuba_data"
TINYOBJLOADER = ROOT / "tinyobjloader" / "models"
WIDTH = 16
SPP = 64
SEED = 11

NAMED_IOR_BUG = (
    "importer bug: a named IOR ('air') in roughplastic's ext_ior is passed on as a string "
    "and refused by the schema; Mitsuba reads named IORs (its IOR table)"
)


@dataclass(frozen=True)
class Xml:
    """An accepted Mitsuba XML file (relative to :data:`MITSUBA_DATA`): its
    ``$name`` parameters, whether it needs ``--approximate``, and how its R3
    is checked (``welch`` against Mitsuba's render, or ``compare`` completes)."""

    file: str
    params: tuple = ()
    approximate: bool = False
    rendered: str = "welch"


@dataclass(frozen=True)
class Obj:
    """An accepted OBJ file (relative to :data:`TINYOBJLOADER`)."""

    file: str


@dataclass(frozen=True)
class Refused:
    """A refused file: ``check`` exits 2 (also with ``--approximate``) and
    its message holds ``expected``; counted under ``feature``."""

    file: str
    params: tuple
    expected: str
    feature: str


XML_ACCEPTED = (
    Xml("docs/scenes/bsdf_twosided_cbox.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_twosided_cbox_onesided.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/emitter_spot_no_texture.xml", (), approximate=False, rendered="welch"),
    Xml("docs/scenes/emitter_spot_texture.xml", (), approximate=True, rendered="compare"),
    Xml("docs/scenes/integrator_depth_1.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_depth_2.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_depth_3.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_depth_inf.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_direct_both.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_direct_bsdf.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_direct_lum.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/sampler_independent_16spp.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/sampler_independent_25spp.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/sampler_ldsampler_16spp.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/sampler_multijitter_16spp.xml", (), approximate=True, rendered="welch"),
    # Mitsuba's own scene of this file (its orthogonal sampler) aborts the process when
    # it is freed ("double free or corruption", Mitsuba 3.9.1): check only
    Xml("docs/scenes/sampler_orthogonal_25spp.xml", (), approximate=True, rendered="compare"),
    Xml("docs/scenes/sampler_stratified_16spp.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_sphere_light_analytic.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_sphere_light_mesh.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/variants_cbox_rgb.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/variants_cbox_spectral.xml", (), approximate=True, rendered="welch"),
    Xml("scenes/cbox/cbox-rgb.xml", (), approximate=True, rendered="welch"),
    Xml("scenes/cbox/cbox-spectral.xml", (), approximate=True, rendered="welch"),
    Xml("scenes/cbox/cbox.xml", (), approximate=True, rendered="welch"),
    Xml("scenes/hello.xml", (), approximate=False, rendered="welch"),
    Xml("scenes/matpreview/matpreview.xml", (), approximate=True, rendered="welch"),
    Xml(
        "tests/scenes/floating_sphere/test_directional_direct.xml",
        (),
        approximate=False,
        rendered="welch",
    ),
    Xml(
        "tests/scenes/mesh_attributes/test_mesh_attributes_3_face_direct.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/mesh_attributes/test_mesh_attributes_3_vertex_direct.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/participating_media/test_homo_roughdielectric_spot_volpath.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml("tests/scenes/spot_light/test_spot_direct.xml", (), approximate=True, rendered="compare"),
    # found through <path> and ../../common with --allow-outside (the loader ignored it before)
    Xml("docs/scenes/bsdf_bumpmap_without.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_conductor_aluminium.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_conductor_gold.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_dielectric_diamond.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_dielectric_glass.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_diffuse_plain.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_diffuse_textured.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_mask_before.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_normalmap_without.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_plastic_default.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_plastic_diffuse.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_plastic_nopreserve.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_plastic_preserve.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_plastic_shiny.xml", (), approximate=True, rendered="welch"),
    Xml(
        "docs/scenes/bsdf_roughconductor_anisotropic_aluminium.xml",
        (),
        approximate=True,
        rendered="welch",
    ),
    Xml("docs/scenes/bsdf_roughconductor_copper.xml", (), approximate=True, rendered="welch"),
    Xml(
        "docs/scenes/bsdf_roughconductor_textured_carbon.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml("docs/scenes/bsdf_roughdielectric_glass.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_roughdielectric_rough.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_roughdielectric_textured.xml", (), approximate=True, rendered="compare"),
    Xml("docs/scenes/bsdf_roughplastic_beckmann.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_roughplastic_diffuse.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_roughplastic_ggx.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_roughplastic_nopreserve.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_roughplastic_preserve.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/bsdf_thindielectric_glass.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/integrator_aov.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/medium_homogeneous_sss.xml", (), approximate=True, rendered="compare"),
    Xml(
        "docs/scenes/medium_homogeneous_sss_textured.xml", (), approximate=True, rendered="compare"
    ),
    Xml("docs/scenes/sensor_perspective.xml", (("spp", "16"),), approximate=True, rendered="welch"),
    Xml(
        "docs/scenes/sensor_perspective_large_fov.xml",
        (("spp", "16"),),
        approximate=True,
        rendered="welch",
    ),
    Xml("docs/scenes/sensor_thinlens.xml", (("spp", "16"),), approximate=True, rendered="compare"),
    Xml(
        "docs/scenes/sensor_thinlens_small_aperture.xml",
        (("spp", "16"),),
        approximate=True,
        rendered="compare",
    ),
    Xml("docs/scenes/shape_cylinder_onesided.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_cylinder_twosided.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_disk.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_disk_parameterization.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_ply_bunny.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_ply_bunny_facet.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_rectangle.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_rectangle_parameterization.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_sphere_basic.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/shape_sphere_parameterization.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/texture_checkerboard.xml", (), approximate=True, rendered="welch"),
    Xml("docs/scenes/texture_mesh_attribute_face.xml", (), approximate=True, rendered="compare"),
    Xml("docs/scenes/texture_mesh_attribute_vertex.xml", (), approximate=True, rendered="compare"),
    Xml(
        "tests/scenes/bsdf_spheres/test_roughdielectric_path.xml",
        (),
        approximate=True,
        rendered="welch",
    ),
    Xml(
        "tests/scenes/bsdf_spheres/test_textured_diffuse_path.xml",
        (),
        approximate=True,
        rendered="welch",
    ),
    Xml(
        "tests/scenes/bsdf_spheres/test_textured_roughconductor_path.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/bsdf_spheres/test_texturedprincipled1_path.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/bsdf_spheres/test_texturedprincipled2_path.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml("tests/scenes/infinite_mirrors/scene_path.xml", (), approximate=False, rendered="welch"),
    Xml(
        "tests/scenes/participating_media/test_homo_dielectric_envmap_volpath.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/participating_media/test_homo_emitter_inside_medium_volpath.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/participating_media/test_homo_obj_inside_medium_volpath.xml",
        (),
        approximate=True,
        rendered="compare",
    ),
    Xml(
        "tests/scenes/participating_media/test_surf_area_light_volpath.xml",
        (),
        approximate=False,
        rendered="welch",
    ),
    Xml(
        "tests/scenes/texture_interp/test_texture_interp_direct.xml",
        (),
        approximate=True,
        rendered="welch",
    ),
)
XML_REFUSED = (
    Refused(
        "tests/scenes/bsdf_spheres/test_roughplastic_linear_path.xml",
        (),
        "found 'air', expected number",
        NAMED_IOR_BUG,
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_roughplastic_nonlinear_path.xml",
        (),
        "found 'air', expected number",
        NAMED_IOR_BUG,
    ),
    Refused(
        "docs/scenes/bsdf_blendbsdf.xml",
        (),
        "unsupported bsdf plugin 'blendbsdf'",
        "bsdf plugin 'blendbsdf'",
    ),
    Refused(
        "tests/scenes/mesh_attributes/test_mesh_attributes_1_face_direct.xml",
        (),
        "unsupported bsdf plugin 'blendbsdf'",
        "bsdf plugin 'blendbsdf'",
    ),
    Refused(
        "docs/scenes/bsdf_bumpmap_with.xml",
        (),
        "unsupported bsdf plugin 'bumpmap'",
        "bsdf plugin 'bumpmap'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_bumpmap_path.xml",
        (),
        "unsupported bsdf plugin 'bumpmap'",
        "bsdf plugin 'bumpmap'",
    ),
    Refused(
        "docs/scenes/bsdf_mask_after.xml",
        (),
        "unsupported bsdf plugin 'mask'",
        "bsdf plugin 'mask'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_arealight_path.xml",
        (),
        "unsupported bsdf plugin 'mask'",
        "bsdf plugin 'mask'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_constant_path.xml",
        (),
        "unsupported bsdf plugin 'mask'",
        "bsdf plugin 'mask'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_envmap_path.xml",
        (),
        "unsupported bsdf plugin 'mask'",
        "bsdf plugin 'mask'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_pointlight_path.xml",
        (),
        "unsupported bsdf plugin 'mask'",
        "bsdf plugin 'mask'",
    ),
    Refused(
        "docs/scenes/bsdf_measured_polarized_fakegold.xml",
        (),
        "unsupported bsdf plugin 'measured_polarized'",
        "bsdf plugin 'measured_polarized'",
    ),
    Refused(
        "docs/scenes/bsdf_measured_polarized_gold.xml",
        (),
        "unsupported bsdf plugin 'measured_polarized'",
        "bsdf plugin 'measured_polarized'",
    ),
    Refused(
        "docs/scenes/bsdf_normalmap_with.xml",
        (),
        "unsupported bsdf plugin 'normalmap'",
        "bsdf plugin 'normalmap'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_normalmap_identity_roughconductor_path.xml",
        (),
        "unsupported bsdf plugin 'normalmap'",
        "bsdf plugin 'normalmap'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_normalmap_path.xml",
        (),
        "unsupported bsdf plugin 'normalmap'",
        "bsdf plugin 'normalmap'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_normalmap_roughconductor_path.xml",
        (),
        "unsupported bsdf plugin 'normalmap'",
        "bsdf plugin 'normalmap'",
    ),
    Refused(
        "tests/scenes/participating_media/test_hetero_sigmat_albedo_volpath.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "tests/scenes/participating_media/test_hetero_sigmat_volpath.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "tests/scenes/participating_media/test_hetero_spectral_sigmat_no_scattering_volpath.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "tests/scenes/participating_media/test_hetero_spectral_sigmat_volpathmis.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "tests/scenes/participating_media/test_homo_area_light_volpath.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "tests/scenes/participating_media/test_homo_null_envmap_volpath.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "tests/scenes/participating_media/test_homo_spectral_sigmat_volpathmis.xml",
        (),
        "unsupported bsdf plugin 'null'",
        "bsdf plugin 'null'",
    ),
    Refused(
        "docs/scenes/bsdf_polarizer_absorbing.xml",
        (),
        "unsupported bsdf plugin 'polarizer'",
        "bsdf plugin 'polarizer'",
    ),
    Refused(
        "docs/scenes/bsdf_polarizer_aligned.xml",
        (),
        "unsupported bsdf plugin 'polarizer'",
        "bsdf plugin 'polarizer'",
    ),
    Refused(
        "docs/scenes/bsdf_polarizer_middle.xml",
        (),
        "unsupported bsdf plugin 'polarizer'",
        "bsdf plugin 'polarizer'",
    ),
    Refused(
        "docs/scenes/bsdf_pplastic.xml",
        (),
        "unsupported bsdf plugin 'pplastic'",
        "bsdf plugin 'pplastic'",
    ),
    Refused(
        "docs/scenes/bsdf_pplastic_diffuse.xml",
        (),
        "unsupported bsdf plugin 'pplastic'",
        "bsdf plugin 'pplastic'",
    ),
    Refused(
        "docs/scenes/bsdf_pplastic_specular.xml",
        (),
        "unsupported bsdf plugin 'pplastic'",
        "bsdf plugin 'pplastic'",
    ),
    Refused(
        "tests/scenes/bsdf_spheres/test_texturedprincipledthin_path.xml",
        (),
        "unsupported bsdf plugin 'principledthin'",
        "bsdf plugin 'principledthin'",
    ),
    Refused(
        "docs/scenes/emitter_projector_constant.xml",
        (),
        "unsupported emitter plugin 'projector'",
        "emitter plugin 'projector'",
    ),
    Refused(
        "docs/scenes/emitter_projector_textured.xml",
        (),
        "unsupported emitter plugin 'projector'",
        "emitter plugin 'projector'",
    ),
    Refused(
        "tests/scenes/projector/test_projector_constant_direct.xml",
        (),
        "unsupported emitter plugin 'projector'",
        "emitter plugin 'projector'",
    ),
    Refused(
        "tests/scenes/projector/test_projector_textured_direct.xml",
        (),
        "unsupported emitter plugin 'projector'",
        "emitter plugin 'projector'",
    ),
    Refused(
        "tests/scenes/various_emitters/test_various_emitters_ptracer.xml",
        (),
        "unsupported emitter plugin 'projector'",
        "emitter plugin 'projector'",
    ),
    Refused(
        "docs/scenes/bsdf_measured_polarized_fakegold_stokes.xml",
        (),
        "<integrator type='stokes'>: Mitsuba refuses it",
        "integrator 'stokes' (polarized mode only)",
    ),
    Refused(
        "docs/scenes/bsdf_measured_polarized_gold_stokes.xml",
        (),
        "<integrator type='stokes'>: Mitsuba refuses it",
        "integrator 'stokes' (polarized mode only)",
    ),
    Refused(
        "docs/scenes/bsdf_pplastic_diffuse_stokes.xml",
        (),
        "<integrator type='stokes'>: Mitsuba refuses it",
        "integrator 'stokes' (polarized mode only)",
    ),
    Refused(
        "docs/scenes/bsdf_pplastic_specular_stokes.xml",
        (),
        "<integrator type='stokes'>: Mitsuba refuses it",
        "integrator 'stokes' (polarized mode only)",
    ),
    Refused(
        "docs/scenes/integrator_stokes_cbox.xml",
        (),
        "<integrator type='stokes'>: Mitsuba refuses it",
        "integrator 'stokes' (polarized mode only)",
    ),
    Refused(
        "docs/scenes/sensor_orthographic.xml",
        (("spp", "16"),),
        "unsupported sensor plugin 'orthographic'",
        "sensor plugin 'orthographic'",
    ),
    Refused(
        "docs/scenes/sensor_orthographic_2.xml",
        (),
        "unsupported sensor plugin 'orthographic'",
        "sensor plugin 'orthographic'",
    ),
    Refused(
        "tests/scenes/orthographic_sensor/test_orthographic_path.xml",
        (),
        "unsupported sensor plugin 'orthographic'",
        "sensor plugin 'orthographic'",
    ),
    Refused(
        "docs/scenes/bsdf_hair_blonde.xml",
        (),
        "unsupported shape plugin 'bsplinecurve'",
        "shape plugin 'bsplinecurve'",
    ),
    Refused(
        "docs/scenes/bsdf_hair_brown.xml",
        (),
        "unsupported shape plugin 'bsplinecurve'",
        "shape plugin 'bsplinecurve'",
    ),
    Refused(
        "docs/scenes/shape_bsplinecurve_basic.xml",
        (),
        "unsupported shape plugin 'bsplinecurve'",
        "shape plugin 'bsplinecurve'",
    ),
    Refused(
        "docs/scenes/shape_bsplinecurve_parameterization.xml",
        (),
        "unsupported shape plugin 'bsplinecurve'",
        "shape plugin 'bsplinecurve'",
    ),
    Refused(
        "docs/scenes/shape_linearcurve_basic.xml",
        (),
        "unsupported shape plugin 'linearcurve'",
        "shape plugin 'linearcurve'",
    ),
    Refused(
        "docs/scenes/shape_linearcurve_parameterization.xml",
        (),
        "unsupported shape plugin 'linearcurve'",
        "shape plugin 'linearcurve'",
    ),
    Refused(
        "docs/scenes/shape_sdfgrid.xml",
        (),
        "unsupported shape plugin 'shapegroup'",
        "shape plugin 'shapegroup'",
    ),
    Refused(
        "docs/scenes/shape_sdfgrid_analytic.xml",
        (),
        "unsupported shape plugin 'shapegroup'",
        "shape plugin 'shapegroup'",
    ),
    Refused(
        "tests/scenes/instancing/test_instancing_path.xml",
        (),
        "unsupported shape plugin 'shapegroup'",
        "shape plugin 'shapegroup'",
    ),
    Refused(
        "tests/scenes/various_shapes/test_various_shapes_path.xml",
        (),
        "unsupported shape plugin 'shapegroup'",
        "shape plugin 'shapegroup'",
    ),
)
OBJ_ACCEPTED = (
    Obj("cornell_box.obj"),
    Obj("cornell_box_multimaterial.obj"),
    Obj("cube-vertex-w-component.obj"),
    Obj("cube-vertexcol.obj"),
    Obj("cube.obj"),
    Obj("issue-138.obj"),
    Obj("issue-161-inconsistent-f.obj"),
    Obj("issue-162-smoothing-group.obj"),
    Obj("issue-235-usemtl-then-o.obj"),
    Obj("issue-244-mtl-searchpaths.obj"),
    Obj("issue-246-usemtl-whitespace.obj"),
    Obj("issue-295-trianguation-failure.obj"),
    Obj("issue-319-002.obj"),
    Obj("issue-319-003.obj"),
    Obj("issue-330.obj"),
    Obj("issue-95-2.obj"),
    Obj("issue-95.obj"),
    Obj("leading-decimal-dot-issue-201.obj"),
    Obj("leading-zero-in-exponent-notation-issue-210.obj"),
    Obj("map-bump.obj"),
    Obj("missing_material_file.obj"),
    Obj("mtl filename with whitespace issue46.obj"),
    Obj("no_material.obj"),
    Obj("norm-texopt.obj"),
    Obj("refl.obj"),
    Obj("skin-weight.obj"),
    Obj("smoothing-normal.obj"),
    Obj("tr-and-d-issue-43.obj"),
    Obj("usemtl-issue-104.obj"),
    Obj("usemtl-issue-68.obj"),
)
OBJ_REFUSED = (
    Refused(
        "colorspace-issue-184.obj",
        (),
        "texture file 'diffuse.jpg' not found",
        "a map_Kd texture that the repository does not hold",
    ),
    Refused(
        "issue-248-texres-texopt.obj",
        (),
        "texture file 'input.jpg' not found",
        "a map_Kd texture that the repository does not hold",
    ),
    Refused(
        "issue-92.obj",
        (),
        "texture file 'tmp.png' not found",
        "a map_Kd texture that the repository does not hold",
    ),
    Refused(
        "mtllib-multiple-files-issue-112.obj",
        (),
        "texture file 'tmp.png' not found",
        "a map_Kd texture that the repository does not hold",
    ),
    Refused(
        "texture-filename-with-whitespace.obj",
        (),
        "texture file 'texture 01.png' not found",
        "a map_Kd texture that the repository does not hold",
    ),
    Refused(
        "texture-options-issue-85.obj",
        (),
        "texture file 'diffuse.jpg' not found",
        "a map_Kd texture that the repository does not hold",
    ),
    Refused(
        "invalid-relative-texture-index.obj",
        (),
        "refers to a missing vertex",
        "an invalid file: a face index out of range",
    ),
    Refused(
        "invalid-relative-vertex-index.obj",
        (),
        "refers to a missing vertex",
        "an invalid file: a face index out of range",
    ),
    Refused(
        "issue-140-zero-face-idx.obj",
        (),
        "vertex index 0 (OBJ counts from 1)",
        "an invalid file: a face index out of range",
    ),
    Refused(
        "invalid-face-definition.obj",
        (),
        "a face needs at least 3 vertices",
        "an invalid file: a face of fewer than 3 vertices",
    ),
    Refused(
        "test-nan.obj",
        (),
        "is not a number",
        "an invalid file: a vertex coordinate that is not a number",
    ),
    Refused(
        "catmark_torus_creases0.obj",
        (),
        "refers to a missing normal",
        "an invalid file: faces name normals that no vn defines",
    ),
    Refused(
        "smoothing-group-two-squares.obj",
        (),
        "refers to a missing normal",
        "an invalid file: faces name normals that no vn defines",
    ),
    Refused(
        "issue-356-leading-spaces-newmtl.obj",
        (),
        "nothing to import",
        "no faces (points, lines or an empty OBJ)",
    ),
    Refused("issue46.obj", (), "nothing to import", "no faces (points, lines or an empty OBJ)"),
    Refused("line-prim.obj", (), "nothing to import", "no faces (points, lines or an empty OBJ)"),
    Refused("points-prim.obj", (), "nothing to import", "no faces (points, lines or an empty OBJ)"),
    Refused("pbr-mat-ext.obj", (), "nothing for the light to fall on", "only emissive faces"),
)


# ----------------------------------------------------------------------------
# check: exit 0, or exit 2 naming the feature
# ----------------------------------------------------------------------------


def _check(path: Path, params: tuple = (), *, approximate: bool) -> tuple[int, str]:
    """``lighting-compare check`` of ``path`` run in this process: (exit, stderr)."""
    argv = ["check", "--allow-outside"] + [f"-D{k}={v}" for k, v in params]
    argv += ["--approximate"] if approximate else []
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = cli.main(argv + [str(path)])
    return rc, err.getvalue()


def _xml(entry) -> pytest.param:
    return pytest.param(entry, id=entry.file)


@pytest.fixture(scope="module", autouse=True)
def _free_mitsuba_scenes():
    """Drop the Mitsuba scenes of this module's renders before the interpreter
    exits: freed in Python's shutdown order, some of the corpus's plugins
    abort the process ("double free or corruption") after every test passed."""
    yield
    gc.collect()
    backend.mitsuba()  # the variant is set: drjit's cleanup below needs it
    import drjit as dr  # noqa: PLC0415 - loaded by the backend above

    dr.sync_thread()
    dr.flush_malloc_cache()


@pytest.mark.parametrize("entry", [_xml(e) for e in XML_ACCEPTED])
def test01_accepted_xml(entry):
    rc, err = _check(MITSUBA_DATA / entry.file, entry.params, approximate=entry.approximate)
    assert rc == 0, err
    if entry.approximate:  # it needs --approximate: without it, exit 2 naming it
        rc, err = _check(MITSUBA_DATA / entry.file, entry.params, approximate=False)
        assert rc == 2 and "import approximation" in err, err


@pytest.mark.parametrize("entry", [_xml(e) for e in XML_REFUSED])
def test02_refused_xml(entry):
    rc, err = _check(MITSUBA_DATA / entry.file, entry.params, approximate=True)
    assert rc == 2 and entry.expected in err, err


@pytest.mark.parametrize("entry", [_xml(e) for e in OBJ_ACCEPTED])
def test03_accepted_obj(entry):
    rc, err = _check(TINYOBJLOADER / entry.file, approximate=False)
    assert rc == 0, err


@pytest.mark.parametrize("entry", [_xml(e) for e in OBJ_REFUSED])
def test04_refused_obj(entry):
    rc, err = _check(TINYOBJLOADER / entry.file, approximate=True)
    assert rc == 2 and entry.expected in err, err


def test05_the_tables_cover_the_corpus():
    """Every scene file of the corpus is in exactly one table."""
    xml = {
        p.relative_to(MITSUBA_DATA).as_posix()
        for p in MITSUBA_DATA.glob("**/*.xml")
        if p.parent.name not in ("fragments", "include")
    }
    listed = [e.file for e in XML_ACCEPTED + XML_REFUSED]
    assert sorted(listed) == sorted(xml)
    obj = {p.name for p in TINYOBJLOADER.glob("*.obj")}
    listed = [e.file for e in OBJ_ACCEPTED + OBJ_REFUSED]
    assert sorted(listed) == sorted(obj)


# ----------------------------------------------------------------------------
# R3 of the accepted XML files against Mitsuba's own render
# ----------------------------------------------------------------------------


def _rewrite(xml: Path, area_ids: set) -> None:
    """The three rewrites of the module docstring, in place: every film
    :data:`WIDTH` pixels wide with a box filter, every luminaire black."""
    tree = ET.parse(xml)
    changed = False
    for film in tree.iter("film"):
        size = {e.get("name"): e for e in film if e.get("name") in ("width", "height")}
        w, h = (size[k].get("value") if k in size else None for k in ("width", "height"))
        try:
            aspect = float(h) / float(w)
        except (TypeError, ValueError):
            aspect = 0.75  # a $res parameter or Mitsuba's 768 x 576 default
        for name, value in (("width", WIDTH), ("height", max(1, round(WIDTH * aspect)))):
            if name not in size:
                size[name] = ET.SubElement(film, "integer", name=name)
            size[name].set("value", str(value))
        for rfilter in film.findall("rfilter"):
            film.remove(rfilter)
        ET.SubElement(film, "rfilter", type="box")
        changed = True
    for shape in tree.iter("shape"):
        lit = any(e.get("type") == "area" for e in shape.findall("emitter")) or any(
            e.get("id") in area_ids for e in shape.findall("ref")
        )
        if not lit:
            continue
        for child in list(shape):
            if child.tag == "bsdf" or (child.tag == "ref" and child.get("id") not in area_ids):
                shape.remove(child)
        black = ET.SubElement(shape, "bsdf", type="diffuse")
        ET.SubElement(black, "rgb", name="reflectance", value="0")
        changed = True
    if changed:
        tree.write(xml)


@pytest.fixture(scope="module")
def rewritten(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("corpus") / "mitsuba_data"
    shutil.copytree(MITSUBA_DATA, root)
    files = list(root.glob("**/*.xml"))
    area_ids = set()
    for xml in files:
        area_ids |= {e.get("id") for e in ET.parse(xml).iter("emitter") if e.get("type") == "area"}
    area_ids.discard(None)
    for xml in files:
        _rewrite(xml, area_ids)
    return root


def _render(mi_scene, integrator, seed):
    return run_moment(mi_scene, integrator, spp=SPP, seed=seed).render({"integrator": integrator})


def _welch(theirs, ours):
    """``validate``'s ``independent`` test of ``ours`` against ``theirs``."""
    return independent_test(theirs, ours)


@functools.lru_cache(maxsize=None)
def _pair(root: Path, entry: Xml):
    """(R3 of the rewritten file, Mitsuba's render of it at an independent
    seed, R3's compiled scene, its integrator)."""
    path = root / entry.file
    scene = load_scene(path, LoadOptions(entry.params, allow_outside=True))
    assert scene.camera.width == WIDTH
    integrator = mitsuba_integrator("path", scene)  # rung R3's, for both renders
    compiled = compile_scene(scene, materials="physical").mi_scene
    ours = _render(compiled, integrator, SEED)
    mi_scene = backend.mitsuba().load_file(str(path), **dict(entry.params))
    theirs = _render(mi_scene, integrator, independent_seed(SEED))
    return ours, theirs, compiled, integrator


WELCH = [e for e in XML_ACCEPTED if e.rendered == "welch"]


#: accepted files whose R3 is known to differ from Mitsuba's render, with the reason
#: (none since a medium is an import approximation: its files only run compare)
KNOWN_DIFFERENT: dict = {}


def _welch_param(entry):
    why = KNOWN_DIFFERENT.get(entry.file)
    marks = [pytest.mark.xfail(strict=True, reason=why)] if why else []
    return pytest.param(entry, id=entry.file, marks=marks)


@pytest.mark.slow
@pytest.mark.parametrize("entry", [_welch_param(e) for e in WELCH])
def test06_r3_equals_mitsubas_render(rewritten, entry):
    ours, theirs, _, _ = _pair(rewritten, entry)
    assert np.isfinite(ours.image).all() and ours.image.max() > 0
    test = _welch(theirs, ours)
    assert test.passed and test.n_tests > 0, test.verdict


def _brighter(mi_scene, factor: float) -> list:
    """Every emitter's radiance, intensity, irradiance or scale times
    ``factor`` (a deliberately wrong import); the keys changed."""
    mi = backend.mitsuba()
    changed = []
    for emitter in mi_scene.emitters():
        params = mi.traverse(emitter)
        keys = [
            k
            for k in params.keys()
            if re.search(r"(^|\.)(radiance|intensity|irradiance)\.value$|(^|\.)scale$", k)
        ]
        for key in keys:
            params[key] = params[key] * factor
        params.update()
        changed += keys
    return changed


#: one file per kind of light: an area light, a spot, an envmap
FAULTY = (
    "scenes/cbox/cbox.xml",
    "docs/scenes/emitter_spot_no_texture.xml",
    "scenes/matpreview/matpreview.xml",
)


@pytest.mark.slow
@pytest.mark.parametrize("entry", [_xml(e) for e in WELCH if e.file in FAULTY])
def test07_a_wrong_import_fails_the_test(rewritten, entry):
    _, theirs, compiled, integrator = _pair(rewritten, entry)
    assert _brighter(compiled, 1.5)
    try:
        wrong = _render(compiled, integrator, SEED)
    finally:
        _brighter(compiled, 1 / 1.5)
    test = _welch(theirs, wrong)
    assert not test.passed, test.verdict


#: The files whose approximation is no rewrite that ``compare`` runs end to end,
#: one of each kind (a whole comparison at quality tiny takes 7-50 s a file
#: here; the textured-roughness files, on the matpreview mesh behind glass, 50):
#: a participating medium, a thin lens, a ``mesh_attribute`` texture. The
#: others of their kind only ``check``.
COMPARED = (
    "tests/scenes/participating_media/test_homo_roughdielectric_spot_volpath.xml",
    "docs/scenes/sensor_thinlens.xml",
    "docs/scenes/texture_mesh_attribute_face.xml",
)


@pytest.mark.slow
def test08_compare_completes():
    """``compare --quality tiny`` exits 0 for one file of each kind of
    approximation that no rewrite undoes (:data:`COMPARED`, one run per set
    of ``-D`` parameters), and for one OBJ."""
    runs: dict = {}
    for e in XML_ACCEPTED:
        if e.rendered == "compare" and e.file in COMPARED:
            runs.setdefault(e.params, []).append(MITSUBA_DATA / e.file)
    assert sum(len(f) for f in runs.values()) == len(COMPARED)
    runs.setdefault((), []).append(TINYOBJLOADER / "cornell_box.obj")
    for params, files in runs.items():
        argv = ["compare", "--quality", "tiny", "--no-cache", "--quiet", "--approximate"]
        argv += ["--allow-outside"] + [f"-D{k}={v}" for k, v in params] + [str(f) for f in files]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            rc = cli.main(argv)
        assert rc == 0, err.getvalue()[-2000:]
