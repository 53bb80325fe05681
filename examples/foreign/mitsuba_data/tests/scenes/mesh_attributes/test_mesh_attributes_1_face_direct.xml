<scene version="3.0.0">
    <path value="../../../common"/>

    <default name="spp" value="32"/>
    <default name="integrator" value="direct"/>

    <emitter type="directional">
        <vector name="direction" value="0,0,1"/>
        <rgb name="irradiance" value="2.0"/>
    </emitter>

    <integrator type="moment">
        <integrator type="$integrator"/>
    </integrator>

    <sensor type="perspective">
        <transform name="to_world">
            <lookat origin="0, 0,-5"
                    target="0, 0, 0"
                    up    ="0, 1, 0"/>
        </transform>

        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>

        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
    </sensor>

	<texture type="mesh_attribute" id="tex">
		<string name="name" value="face_weight"/>
	</texture>

    <bsdf type="blendbsdf" id="bsdf">
        <ref name="weight" id="tex"/>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0 .5 .5"/>
        </bsdf>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="1 1 0"/>
        </bsdf>
    </bsdf>

    <shape type="ply">
        <string name="filename" value="meshes/sphere_attribute.ply"/>
        <transform name="to_world">
            <translate value="0,0,1"/>
        </transform>
        <ref id="bsdf"/>
    </shape>

</scene>
