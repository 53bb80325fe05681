<?xml version="1.0" encoding="utf-8"?>
<!-- The camera every render test scene includes: axis-aligned, so that its
     float32 look-at matrix (the project rebuilds it from origin, target and
     up) is exactly Mitsuba's; 32 x 24 pixels, box filter. -->
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="4"/>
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
</scene>
