<?xml version="1.0" encoding="utf-8"?>
<!-- Area lights turned to face down in other ways: a rectangle facing up,
     with flip_normals, and a disk mirrored by a negative scale. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <shape type="rectangle">
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="-90"/>
            <translate x="-1" y="1.5" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="8 7 6"/>
        </emitter>
    </shape>
    <shape type="disk">
        <transform name="to_world">
            <scale x="-0.5" y="0.5" z="0.5"/>
            <rotate x="1" angle="90"/>
            <translate x="1" y="1.5" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="6 7 8"/>
        </emitter>
    </shape>
</scene>
