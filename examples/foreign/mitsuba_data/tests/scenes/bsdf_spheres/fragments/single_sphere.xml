<scene version='2.0.0'>
    <default name="spp" value="128"/>
    <default name="integrator" value="path"/>

    <integrator type="moment">
        <integrator type="$integrator">
            <integer name="max_depth" value="2"/>
        </integrator>
    </integrator>

    <sensor type="perspective">
        <float name="near_clip" value="1"/>
        <float name="far_clip" value="1000"/>

        <transform name="to_world">
            <lookat target="0.0, 0.0, 0.0"
                    origin="-4.0, 0.0, 0.0"
                    up    ="0.0, 0.0, 1.0"/>
        </transform>

        <film type="hdrfilm">
            <rfilter type="box"/>
            <integer name="width" value="48"/>
            <integer name="height" value="48"/>
			<string name="pixel_format" value="rgb"/>
			<string name="component_format" value="float32"/>
        </film>

        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
    </sensor>

    <!-- area light -->
    <shape type="obj">
        <string name="filename" value="meshes/rectangle.obj"/>
        <transform name="to_world">
            <rotate y="1" angle="120"/>
            <scale x="2" y="2" z="2"/>
            <translate x="-4" y="0.0" z="6"/>
        </transform>
        <bsdf type="diffuse" id="light">
            <spectrum name="reflectance" value="400:0.78, 500:0.78, 600:0.78, 700:0.78"/>
        </bsdf>
        <emitter type="area">
            <spectrum name="radiance" value="400:0, 500:8, 600:15.6, 700:18.4"/>
        </emitter>
    </shape>

    <!-- envmap -->
    <emitter type="envmap">
		<string name="filename" value="textures/museum.exr"/>
	</emitter>

    <!-- point light -->
    <emitter type="point">
        <point name="position" x="-4" y="0.0" z="-6.0"/>
        <rgb name="intensity" value="300"/>
    </emitter>
</scene>
