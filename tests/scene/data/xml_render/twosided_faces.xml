<?xml version="1.0" encoding="utf-8"?>
<!-- A twosided plate whose two faces are different BSDFs, its back toward the camera:
     an import approximation (the project's materials have one BSDF), rendered with the
     front's on both faces, as twosided_front.xml says. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/room.xml"/>

    <shape type="rectangle">
        <transform name="to_world">
            <!-- a half turn about y: its back faces the camera -->
            <matrix value="-1 0 0 0  0 1 0 0  0 0 -1 0  0 0 0 1"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><rgb name="reflectance" value="0.9 0.9 0.2"/></bsdf>
            <bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.2 0.2 0.9"/></bsdf>
        </bsdf>
    </shape>
    <emitter type="point">
        <point name="position" value="1 2.5 3"/>
        <rgb name="intensity" value="12"/>
    </emitter>
</scene>
