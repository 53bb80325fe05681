<?xml version="1.0" encoding="utf-8"?>
<!-- An oblique look-at camera; its sampler's own seed is $seed (Mitsuba adds
     it to the seed it renders with). -->
<scene version="3.0.0">
    <default name="seed" value="0"/>

    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="2 1.5 5" target="0 -0.3 0" up="0.1 1 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
            <integer name="seed" value="$seed"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="24"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <include filename="parts/room.xml"/>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate y="1" angle="30"/>
            <translate y="-0.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.7 0.5 0.2"/></bsdf>
    </shape>
    <emitter type="point">
        <point name="position" value="0 2.5 3"/>
        <rgb name="intensity" value="15"/>
    </emitter>
</scene>
