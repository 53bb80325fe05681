<?xml version="1.0" encoding="utf-8"?>
<!-- The analytic shapes with their own parameters: rectangle, disk,
     sphere (center, radius), cube, cylinder (radius, p0, p1). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>

    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
            <translate y="-1"/>
        </transform>
    </shape>
    <shape type="disk">
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate y="1" angle="20"/>
            <translate x="-1.5" y="0.8" z="-0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.9 0.4 0.1"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <translate x="1.5" y="-0.5" z="0"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3 0.8 0.3"/></bsdf>
    </shape>
    <shape type="cylinder">
        <float name="radius" value="0.25"/>
        <point name="p0" value="1.5 0 -0.5"/>
        <point name="p1" value="1 1.5 -1"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.8 0.8"/></bsdf>
    </shape>

    <emitter type="point">
        <point name="position" value="-1 2.5 2"/>
        <rgb name="intensity" value="15"/>
    </emitter>
</scene>
