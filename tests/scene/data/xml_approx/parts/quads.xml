<?xml version="1.0" encoding="utf-8"?>
<!-- Six Lambertian quads facing a directional light, each textured by the same 4 x 4
     bitmap over uv in [-0.75, 1.75]^2: every wrap_mode and filter_type of Mitsuba's
     bitmap, and the defaults (top right). Included by the scenes beside it. -->
<scene version="3.0.0">
    <shape type="rectangle" id="clamp_bilinear">
        <transform name="to_world">
            <translate x="-2.2" y="1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <string name="wrap_mode" value="clamp"/>
                <transform name="to_uv">
                    <scale x="2.5" y="2.5"/>
                    <translate x="-0.75" y="-0.75"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="mirror_bilinear">
        <transform name="to_world">
            <translate x="0" y="1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <string name="wrap_mode" value="mirror"/>
                <transform name="to_uv">
                    <scale x="2.5" y="2.5"/>
                    <translate x="-0.75" y="-0.75"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="defaults">
        <transform name="to_world">
            <translate x="2.2" y="1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <transform name="to_uv">
                    <scale x="2.5" y="2.5"/>
                    <translate x="-0.75" y="-0.75"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="clamp_nearest">
        <transform name="to_world">
            <translate x="-2.2" y="-1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <string name="wrap_mode" value="clamp"/>
                <string name="filter_type" value="nearest"/>
                <transform name="to_uv">
                    <scale x="2.5" y="2.5"/>
                    <translate x="-0.75" y="-0.75"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="mirror_nearest">
        <transform name="to_world">
            <translate x="0" y="-1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <string name="wrap_mode" value="mirror"/>
                <string name="filter_type" value="nearest"/>
                <transform name="to_uv">
                    <scale x="2.5" y="2.5"/>
                    <translate x="-0.75" y="-0.75"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="repeat_nearest">
        <transform name="to_world">
            <translate x="2.2" y="-1.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <string name="wrap_mode" value="repeat"/>
                <string name="filter_type" value="nearest"/>
                <transform name="to_uv">
                    <scale x="2.5" y="2.5"/>
                    <translate x="-0.75" y="-0.75"/>
                </transform>
            </texture>
        </bsdf>
    </shape>
    <emitter type="directional">
        <vector name="direction" x="0" y="0" z="-1"/>
        <rgb name="irradiance" value="3"/>
    </emitter>
</scene>
