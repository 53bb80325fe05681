<?xml version="1.0" encoding="utf-8"?>
<!-- BSDFs declared by id, for <ref> (structure.xml). -->
<scene version="3.0.0">
    <bsdf type="diffuse" id="terracotta">
        <rgb name="reflectance" value="$reflectance"/>
    </bsdf>
    <bsdf type="roughplastic" id="glossy">
        <rgb name="diffuse_reflectance" value="0.2 0.3 0.7"/>
        <float name="alpha" value="0.2"/>
    </bsdf>
</scene>
