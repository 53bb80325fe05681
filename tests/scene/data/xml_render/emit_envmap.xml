<?xml version="1.0" encoding="utf-8"?>
<!-- An environment map (the studio of scripts/make_studio_envmap.py at 64 x 33),
     turned 120 degrees about +y and scaled: Mitsuba's envmap in every rung from R0E on. -->
<scene version="3.0.0">
    <include filename="parts/sensor.xml"/>
    <include filename="parts/objects.xml"/>

    <emitter type="envmap">
        <string name="filename" value="envmaps/studio64.exr"/>
        <float name="scale" value="1.5"/>
        <transform name="to_world">
            <rotate y="1" angle="120"/>
        </transform>
    </emitter>
</scene>
