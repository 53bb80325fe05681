<?xml version="1.0" encoding="utf-8"?>
<!-- An area light on a cylinder (a tube lamp). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <shape type="cylinder">
        <point name="p0" value="-1 1.5 0.5"/>
        <point name="p1" value="1 1.5 0.5"/>
        <float name="radius" value="0.125"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="8"/>
        </emitter>
    </shape>
</scene>
