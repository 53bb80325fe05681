<scene version="3.0.0">

    <bsdf type="diffuse" id="box">
        <rgb name="reflectance" value="0.75"/>
    </bsdf>

    <bsdf type="diffuse" id="white">
        <rgb name="reflectance" value="0.75"/>
    </bsdf>

    <bsdf type="diffuse" id="red">
        <rgb name="reflectance" value="0.75"/>
    </bsdf>

    <bsdf type="diffuse" id="green">
        <rgb name="reflectance" value="0.75"/>
    </bsdf>

    <bsdf type="diffuse" id="light">
        <rgb name="reflectance" value="0.75"/>
    </bsdf>

</scene>
