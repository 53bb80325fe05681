<?xml version="1.0" encoding="utf-8"?>
<!-- The field of view along each fov_axis ($axis: x, y, smaller, larger,
     diagonal) on a landscape or portrait film ($width x $height). -->
<scene version="3.0.0">
    <default name="axis" value="x"/>
    <default name="fov" value="40"/>
    <default name="width" value="32"/>
    <default name="height" value="24"/>

    <integrator type="path">
        <integer name="max_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="$fov"/>
        <string name="fov_axis" value="$axis"/>
        <transform name="to_world">
            <lookat origin="0 0 6" target="0 0 0" up="0 1 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="32"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/>
            <integer name="height" value="$height"/>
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
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <transform name="to_uv"><scale value="4"/></transform>
            </texture>
        </bsdf>
    </shape>
    <emitter type="point">
        <point name="position" value="0 2.5 3"/>
        <rgb name="intensity" value="15"/>
    </emitter>
</scene>
