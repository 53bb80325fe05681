<?xml version="1.0" encoding="utf-8"?>
<!-- A directional light along a direction vector (not normalised). -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="directional">
        <vector name="direction" x="1" y="-2" z="-1"/>
        <rgb name="irradiance" value="2 1.8 1.5"/>
    </emitter>
</scene>
