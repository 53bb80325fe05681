<scene version="3.0.0">
    <path value="../../common"/>

    <bsdf type="diffuse" id="object_bsdf">
        <texture name="reflectance" type="bitmap">
            <string name="filename" value="textures/floor_tiles.jpg"/>
        </texture>
	</bsdf>

    <include filename="include/matpreview.xml"/>
</scene>