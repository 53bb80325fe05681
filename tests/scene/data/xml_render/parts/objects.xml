<?xml version="1.0" encoding="utf-8"?>
<!-- The floor, the wall and two diffuse objects the emitter scenes light. -->
<scene version="3.0.0">
    <include filename="room.xml"/>
    <shape type="sphere">
        <point name="center" x="-0.75" y="-0.25" z="0"/>
        <float name="radius" value="0.75"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.3 0.2"/></bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <translate x="1.25" y="-0.5" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2 0.6 0.8"/></bsdf>
    </shape>
</scene>
