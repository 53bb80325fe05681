<scene version='2.0.0'>
    <path value="../../../common"/>

    <default name="integrator" value="volpath"/>

    <emitter type="envmap">
		<string name="filename" value="textures/museum.exr"/>
	</emitter>

    <include filename="include/test-scene-base-no-bg.xml"/>

    <medium id="medium1" type="homogeneous">
        <float name="scale" value="0.5"/>
        <rgb name="sigma_t" value="1, 1, 1"/>
        <rgb name="albedo" value="0.99, 0.7, 0.99"/>
        <phase type="isotropic" />
    </medium>
    <shape type="obj">
        <string name="filename" value="meshes/sphere_tiny.obj"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="water" />
            <string name="ext_ior" value="air" />
        </bsdf>
        <ref id="medium1" name="interior"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="meshes/sphere_base.obj"/>
        <bsdf type="dielectric">
            <string name="int_ior" value="water" />
            <string name="ext_ior" value="air" />
        </bsdf>
        <ref id="medium1" name="interior"/>
    </shape>

</scene>
