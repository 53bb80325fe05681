<?xml version="1.0" encoding="utf-8"?>
<!-- A spot light aimed by a look-at to_world, cutoff and beam width given. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="-1 2.5 2.5" target="0.3 -1 0" up="0 1 0"/>
        </transform>
        <rgb name="intensity" value="30"/>
        <float name="cutoff_angle" value="30"/>
        <float name="beam_width" value="20"/>
    </emitter>
</scene>
