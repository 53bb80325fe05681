<scene version='2.0.0'>
    <path value="../../../common"/>

    <default name="integrator" value="volpath"/>

    <emitter type="envmap">
		<string name="filename" value="textures/museum.exr"/>
	</emitter>

    <include filename="include/test-scene-base.xml"/>

    <shape type="obj">
        <string name="filename" value="meshes/sphere_tiny.obj"/>
        <bsdf type="plastic">
            <rgb name="diffuse_reflectance" value="0.5, 0.3, 0.2"/>
        </bsdf>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/sphere_base.obj"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.2, 0.7, 0.7"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/angled_cube.obj"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.0, 0.0, 0.0"/>

        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="18.387, 10.9873, 8.75357"/>
        </emitter>

        <transform name="to_world">
            <translate x="0.8" y="0.0" z="0.0"/>
        </transform>
    </shape>

</scene>
