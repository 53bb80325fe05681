<?xml version="1.0" encoding="utf-8"?>
<!-- to_world from each transform step: translate, rotate, scale, matrix,
     lookat, and all of them composed in document order. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/room.xml"/>

    <shape type="sphere" id="translated">
        <float name="radius" value="0.5"/>
        <transform name="to_world">
            <translate x="-1.6" y="0.6" z="0.3"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.2 0.2"/></bsdf>
    </shape>
    <shape type="cube" id="rotated">
        <transform name="to_world">
            <rotate x="0.6" y="0.8" angle="37"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.8 0.2"/></bsdf>
    </shape>
    <shape type="disk" id="scaled">
        <transform name="to_world">
            <scale x="0.9" y="0.4" z="1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.2 0.8"/></bsdf>
    </shape>
    <shape type="cube" id="matrix">
        <transform name="to_world">
            <matrix value="0.3 0.1 0 1.5  0 0.35 0.05 -0.6  -0.1 0 0.3 0.4  0 0 0 1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.8 0.2"/></bsdf>
    </shape>
    <shape type="rectangle" id="looking">
        <transform name="to_world">
            <scale value="0.4"/>
            <lookat origin="1.4 0.9 0" target="0 0 3" up="0 1 0"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.2 0.8"/></bsdf>
    </shape>
    <shape type="cylinder" id="composed">
        <float name="radius" value="0.3"/>
        <transform name="to_world">
            <scale x="1" y="1" z="1.2"/>
            <rotate x="1" angle="-70"/>
            <rotate y="1" angle="25"/>
            <translate x="-0.5" y="-0.95" z="1.2"/>
            <matrix value="1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.8 0.8"/></bsdf>
    </shape>

    <emitter type="point">
        <point name="position" value="0.5 2.5 3"/>
        <rgb name="intensity" value="15"/>
    </emitter>
</scene>
