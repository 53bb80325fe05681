<?xml version="1.0" encoding="utf-8"?>
<!-- A gold sphere and a copper block under a curved light panel (an OBJ mesh
     emitter of six facets, each emitting toward the panel's axis), on a
     rough-plastic floor before a grey wall. Written for lighting-compare in
     Mitsuba 3's own format: rung R3 renders these BSDFs as Mitsuba does;
     the Phong side gets kd 0 and ks from the metals' normal-incidence
     reflectance (their colour), a shininess from their roughness, and the
     panel as one cosine lobe per facet at its centroid (the center
     strategy). Rough conductors have no diffuse part: what the classic
     model's highlight misses of a metal's broad, coloured glossy
     reflection shows in the material step. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res_x" value="160"/>
    <default name="res_y" value="112"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <string name="fov_axis" value="x"/>
        <transform name="to_world">
            <lookat origin="0, 1.7, 4.6" target="0, 0.55, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
            <integer name="seed" value="51"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res_x"/>
            <integer name="height" value="$res_y"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="roughplastic" id="floor_coat">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.3"/>
        <float name="int_ior" value="1.5"/>
        <rgb name="diffuse_reflectance" value="0.45, 0.43, 0.4"/>
    </bsdf>

    <bsdf type="twosided" id="wall">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.55, 0.55, 0.58"/>
        </bsdf>
    </bsdf>

    <bsdf type="roughconductor" id="gold">
        <string name="material" value="Au"/>
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.15"/>
    </bsdf>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="4"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <ref id="floor_coat"/>
    </shape>

    <shape type="rectangle" id="back_wall">
        <transform name="to_world">
            <scale x="4" y="2"/>
            <translate y="2" z="-1.6"/>
        </transform>
        <ref id="wall"/>
    </shape>

    <shape type="sphere" id="gold_sphere">
        <point name="center" x="-0.55" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <ref id="gold"/>
    </shape>

    <shape type="cube" id="copper_block">
        <transform name="to_world">
            <scale value="0.3"/>
            <rotate y="1" angle="30"/>
            <translate x="0.65" y="0.3" z="0.15"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="roughconductor">
                <string name="material" value="Cu"/>
                <float name="alpha" value="0.3"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="obj" id="lamp">
        <string name="filename" value="meshes/lamp_panel.obj"/>
        <transform name="to_world">
            <translate y="1.95" z="0.4"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="7, 6.6, 6"/>
        </emitter>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0"/>
        </bsdf>
    </shape>
</scene>
