<?xml version="1.0" encoding="utf-8"?>
<!-- A floor and a back wall (diffuse), shared by the render test scenes. -->
<scene version="3.0.0">
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="4"/>
            <translate y="-1"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.6 0.55 0.5"/>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall">
        <transform name="to_world">
            <scale value="4"/>
            <translate z="-2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.4 0.5 0.6"/>
        </bsdf>
    </shape>
</scene>
