<?xml version="1.0" encoding="utf-8"?>
<!-- A point light, placed by its position. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="point">
        <point name="position" value="1 2.5 2"/>
        <rgb name="intensity" value="12 10 8"/>
    </emitter>
</scene>
