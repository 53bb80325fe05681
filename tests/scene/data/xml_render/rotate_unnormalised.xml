<?xml version="1.0" encoding="utf-8"?>
<!-- A rotation about an axis that is not of unit length ("1 1 0"): Mitsuba
     uses the axis as given, so the matrix also scales and shears. -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="2"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0 0 6" target="0 0 0" up="0 1 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="64"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="24"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.75"/>
            <rotate value="1 1 0" angle="37"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8"/></bsdf>
    </shape>
    <emitter type="point">
        <point name="position" value="1 2.5 4"/>
        <rgb name="intensity" value="20"/>
    </emitter>
</scene>
