<?xml version="1.0" encoding="utf-8"?>
<!-- include, default + $param, ref ids (bare and named), nested objects
     (a checkerboard inside a diffuse inside a twosided inside a shape). -->
<scene version="3.0.0">
    <default name="reflectance" value="0.7 0.3 0.2"/>
    <default name="intensity" value="12"/>
    <default name="radius" value="0.75"/>

    <include filename="parts/sensor.xml"/>
    <include filename="parts/materials.xml"/>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
            <translate y="-1"/>
        </transform>
        <ref id="terracotta"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="-1" y="-0.25" z="0"/>
        <float name="radius" value="$radius"/>
        <ref name="bsdf" id="glossy"/>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <translate x="1.25" y="-0.5"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="checkerboard" name="reflectance">
                    <rgb name="color0" value="0.9 0.8 0.1"/>
                    <rgb name="color1" value="0.1 0.2 0.3"/>
                    <transform name="to_uv">
                        <scale x="3" y="3"/>
                    </transform>
                </texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="4"/>
            <translate z="-2"/>
        </transform>
        <ref id="terracotta"/>
    </shape>

    <emitter type="point">
        <point name="position" value="1 2.5 2"/>
        <rgb name="intensity" value="$intensity"/>
    </emitter>
</scene>
