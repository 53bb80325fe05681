<?xml version="1.0" encoding="utf-8"?>
<!-- A point light placed by its to_world (a translation). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="point">
        <transform name="to_world">
            <translate x="-1.5" y="2" z="2.5"/>
        </transform>
        <rgb name="intensity" value="12 10 8"/>
    </emitter>
</scene>
