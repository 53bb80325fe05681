<?xml version="1.0" encoding="utf-8"?>
<!-- Transparent BSDFs (rendered with volpath): a dielectric sphere, a
     thindielectric pane, a principled sphere with specular transmission;
     lit through them by an area light and a constant environment. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/room.xml"/>
    <!-- before the area light: Mitsuba lists a shape's emitter after the others -->
    <emitter type="constant">
        <rgb name="radiance" value="0.25"/>
    </emitter>

    <shape type="sphere">
        <point name="center" x="-1.25" y="-0.25" z="0.5"/>
        <float name="radius" value="0.75"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="bk7"/>
            <float name="ext_ior" value="1"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale x="0.5" y="0.75" z="1"/>
            <rotate y="1" angle="20"/>
            <translate x="0.25" y="-0.25" z="1"/>
        </transform>
        <bsdf type="thindielectric">
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.5" y="-0.5" z="0"/>
        <float name="radius" value="0.5"/>
        <bsdf type="principled">
            <rgb name="base_color" value="0.9 0.6 0.3"/>
            <float name="roughness" value="0.25"/>
            <float name="spec_trans" value="0.75"/>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate x="1" angle="90"/>
            <translate y="1.75" z="0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="10"/>
        </emitter>
    </shape>
</scene>
