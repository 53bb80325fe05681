<?xml version="1.0" encoding="utf-8"?>
<!-- Opaque BSDFs on spheres: plastic, roughplastic, conductor (named
     material), roughconductor (eta and k, GGX), principled; a twosided plate
     shows its BSDF on its back, a one-sided diffuse plate its black back
     (a twosided of two different faces is in twosided_faces.xml: an import
     approximation). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/room.xml"/>

    <shape type="sphere">
        <point name="center" x="-1.5" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.7 0.2 0.1"/>
            <float name="int_ior" value="1.6"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.1 0.6 0.2"/>
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.25"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.5" y="0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="conductor">
            <string name="material" value="Au"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-1.5" y="-0.5" z="0.5"/>
        <float name="radius" value="0.5"/>
        <bsdf type="roughconductor">
            <rgb name="eta" value="0.2 0.9 1.1"/>
            <rgb name="k" value="3.9 2.4 2.2"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.125"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0" y="-0.5" z="0.5"/>
        <float name="radius" value="0.5"/>
        <bsdf type="principled">
            <rgb name="base_color" value="0.2 0.4 0.9"/>
            <float name="metallic" value="0.25"/>
            <float name="roughness" value="0.5"/>
            <float name="clearcoat" value="0.5"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <!-- a half turn about y: its back faces the camera -->
            <matrix value="-0.5 0 0 1.5  0 0.5 0 -0.5  0 0 -0.5 0.5  0 0 0 1"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.2 0.2 0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <matrix value="-0.25 0 0 1.5  0 0.25 0 0.5  0 0 -0.25 1.25  0 0 0 1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.9"/></bsdf>
    </shape>

    <emitter type="point">
        <point name="position" value="1 2.5 3"/>
        <rgb name="intensity" value="12"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.25"/>
    </emitter>
</scene>
