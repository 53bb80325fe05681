<?xml version="1.0" encoding="utf-8"?>
<!-- Every emitter at once, in document order. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="point">
        <point name="position" value="1 2.5 2"/>
        <rgb name="intensity" value="6 5 4"/>
    </emitter>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate x="1" angle="90"/>
            <translate y="1.75" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="6 5 4"/>
        </emitter>
    </shape>
    <emitter type="directional">
        <vector name="direction" x="1" y="-2" z="-1"/>
        <rgb name="irradiance" value="1 0.9 0.7"/>
    </emitter>
    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="-1 2.5 2.5" target="0.3 -1 0" up="0 1 0"/>
        </transform>
        <rgb name="intensity" value="15"/>
        <float name="cutoff_angle" value="30"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.2"/>
    </emitter>
</scene>
