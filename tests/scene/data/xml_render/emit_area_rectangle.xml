<?xml version="1.0" encoding="utf-8"?>
<!-- An area light on a rectangle (black BSDF: the project's area lights are black). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="90"/>
            <translate y="1.5" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="12 11 9"/>
        </emitter>
    </shape>
</scene>
