<scene version="3.0.0">
    <path value="../../common"/>

    <bsdf type="blendbsdf" id="object_bsdf">
        <texture name="weight" type="bitmap">
            <string name="filename" value="textures/noise_01.jpg"/>
        </texture>

        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0"/>
        </bsdf>

        <bsdf type="conductor" id="gold">
            <spectrum name="eta" value="300:1.8, 400:1.65, 500:0.9, 600:0.2, 700:0.16, 800:0.18"/>
            <spectrum name="k" value="300:1.92, 400:1.95, 500:1.95, 600:2.97, 700:3.8, 800:5.12"/>
        </bsdf>
    </bsdf>

    <include filename="include/matpreview.xml"/>
</scene>