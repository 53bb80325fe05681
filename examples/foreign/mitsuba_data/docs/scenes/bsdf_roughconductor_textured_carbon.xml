<scene version="3.0.0">
    <path value="../../common"/>

    <bsdf type="roughconductor" id="object_bsdf">
        <string name="distribution" value="beckmann"/>
        <texture name="alpha_u" type="checkerboard">
            <transform name="to_uv">
                <scale x="25" y="25"/>
            </transform>
            <float name="color0" value="0.05"/>
            <float name="color1" value="0.3"/>
        </texture>
        <texture name="alpha_v" type="checkerboard">
            <transform name="to_uv">
                <scale x="25" y="25"/>
            </transform>
            <float name="color0" value="0.3"/>
            <float name="color1" value="0.05"/>
        </texture>
        <string name="material" value="a-C"/>
	</bsdf>

    <include filename="include/matpreview.xml"/>
</scene>