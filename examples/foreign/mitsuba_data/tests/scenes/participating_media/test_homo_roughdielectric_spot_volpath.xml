<scene version='3.0.0'>
    <path value="../../../common"/>

    <default name="spp" value="64"/>
    <default name="res" value="48"/>

    <default name="integrator" value="volpath"/>

    <include filename="include/test-scene-base-no-bg.xml"/>

    <emitter type="spot">
        <rgb name="intensity" value="1.0"/>
        <float name="cutoff_angle" value="60"/>
        <transform name="to_world">
            <lookat target="0.0, 0.5, 0.0"
                    origin="0.0, -0.5, -2.0"
                    up    ="0.0, 1.0, 0.0"/>
        </transform>
	</emitter>

    <medium id="medium1" type="homogeneous">
        <rgb name="albedo" value="0.101, 0.105, 0.109"/>
        <rgb name="sigma_t" value="0.102, 0.993, 0.103"/>
        <phase type="isotropic" />
        <float name="scale" value="1"/>
    </medium>
    
    <default name="int_ior" value="1.3"/>

    <shape type="obj">
        <string name="filename" value="meshes/sphere_tiny.obj"/>
        <bsdf type="roughdielectric">
            <float name="alpha" value="0.3"/>
            <float name="int_ior" value="$int_ior"/>
            <string name="ext_ior" value="air"/>
        </bsdf>
        <ref id="medium1" name="interior"/>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere_base.obj"/>
        <bsdf type="roughdielectric">
            <float name="alpha" value="0.3"/>
            <float name="int_ior" value="$int_ior"/>
            <string name="ext_ior" value="air"/>
        </bsdf>
        <ref id="medium1" name="interior"/>
    </shape>
</scene>
