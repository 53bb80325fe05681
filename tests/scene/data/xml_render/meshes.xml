<?xml version="1.0" encoding="utf-8"?>
<!-- Mesh shapes: obj (no normals: Mitsuba's vertex normals), the same obj
     with face_normals, ply (its own vertex normals), serialized. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/room.xml"/>

    <shape type="obj">
        <string name="filename" value="meshes/pyramid.obj"/>
        <transform name="to_world">
            <scale value="1.2"/>
            <rotate y="1" angle="20"/>
            <translate x="-1.6" y="-1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.3 0.2"/></bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/pyramid.obj"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <scale value="1.2"/>
            <rotate y="1" angle="20"/>
            <translate x="-0.3" y="-1"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.3 0.2"/></bsdf>
    </shape>
    <shape type="ply">
        <string name="filename" value="meshes/octahedron.ply"/>
        <transform name="to_world">
            <scale value="0.6"/>
            <rotate x="0.6" z="0.8" angle="30"/>
            <translate x="1" y="0.2"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.7 0.3"/></bsdf>
    </shape>
    <shape type="serialized">
        <string name="filename" value="meshes/tetra.serialized"/>
        <transform name="to_world">
            <translate x="2" y="-0.5" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.3 0.4 0.9"/></bsdf>
    </shape>

    <emitter type="point">
        <point name="position" value="0 2.5 3"/>
        <rgb name="intensity" value="15"/>
    </emitter>
</scene>
