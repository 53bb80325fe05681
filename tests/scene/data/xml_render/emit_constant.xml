<?xml version="1.0" encoding="utf-8"?>
<!-- A constant environment, the only light. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="constant">
        <rgb name="radiance" value="0.8 0.9 1"/>
    </emitter>
</scene>
