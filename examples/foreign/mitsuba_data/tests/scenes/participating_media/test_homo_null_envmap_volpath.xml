<scene version='2.0.0'>
    <path value="../../../common"/>

    <default name="integrator" value="volpath"/>

    <emitter type="envmap">
		<string name="filename" value="textures/museum.exr"/>
	</emitter>

    <include filename="include/test-scene-base.xml"/>

    <medium id="medium1" type="homogeneous">
        <float name="scale" value="3.0"/>
        <rgb name="sigma_t" value="1, 1, 1"/>
        <rgb name="albedo" value="0.99, 0.5, 0.5"/>
        <phase type="isotropic" />
    </medium>
    <shape type="obj">
        <string name="filename" value="meshes/sphere_tiny.obj"/>
        <bsdf type="null">
        </bsdf>
        <ref id="medium1" name="interior"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/sphere_base.obj"/>
        <bsdf type="null">
        </bsdf>
        <ref id="medium1" name="interior"/>
    </shape>

</scene>
