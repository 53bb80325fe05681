<?xml version="1.0"?>
<scene version="3.0.0">
    <bsdf type="roughplastic" id="plastic">
        <string name="distribution" value="ggx"/>
        <float name="alpha" value="0.2"/>
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1.0"/>
        <rgb name="diffuse_reflectance" value="0.1, 0.2, 0.6"/>
    </bsdf>

    <bsdf type="twosided" id="gold">
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.1"/>
        </bsdf>
    </bsdf>

    <bsdf type="dielectric" id="glass">
        <string name="int_ior" value="bk7"/>
    </bsdf>

    <bsdf type="diffuse" id="wood">
        <texture type="bitmap" name="reflectance">
            <string name="filename" value="textures/grid.png"/>
        </texture>
    </bsdf>
</scene>
