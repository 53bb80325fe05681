<scene version="3.0.0">
    <path value="../../common"/>

    <bsdf type="roughplastic" id="object_bsdf">
        <texture name="diffuse_reflectance" type="bitmap">
            <string name="filename" value="textures/floor_tiles.jpg"/>
        </texture>
        <boolean name="nonlinear" value="true"/>
	</bsdf>

    <include filename="include/matpreview.xml"/>
</scene>