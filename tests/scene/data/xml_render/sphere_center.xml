<?xml version="1.0" encoding="utf-8"?>
<!-- A sphere placed by center and radius that float32 cannot hold exactly. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/room.xml"/>

    <shape type="sphere">
        <point name="center" x="-0.3" y="-0.2" z="0.1"/>
        <float name="radius" value="0.7"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8 0.4 0.2"/></bsdf>
    </shape>
    <emitter type="point">
        <point name="position" value="1 2.5 2"/>
        <rgb name="intensity" value="12"/>
    </emitter>
</scene>
