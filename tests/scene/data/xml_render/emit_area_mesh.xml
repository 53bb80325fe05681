<?xml version="1.0" encoding="utf-8"?>
<!-- An area light on a mesh (an obj pyramid, upside down; black BSDF). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <shape type="obj">
        <string name="filename" value="meshes/pyramid.obj"/>
        <transform name="to_world">
            <scale value="0.7"/>
            <rotate x="1" angle="180"/>
            <translate x="0.25" y="2" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="6 5 4"/>
        </emitter>
    </shape>
</scene>
