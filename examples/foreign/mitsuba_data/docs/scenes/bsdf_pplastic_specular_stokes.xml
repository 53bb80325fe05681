<scene version="3.0.0">
    <path value="../../common"/>

    <bsdf type="pplastic" id="object_bsdf">
        <rgb name="diffuse_reflectance" value="0"/>
        <float name="alpha" value="0.06"/>
    </bsdf>

    <include filename="include/matpreview_stokes.xml"/>
</scene>