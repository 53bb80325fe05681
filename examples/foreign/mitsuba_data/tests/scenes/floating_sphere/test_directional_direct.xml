<scene version="3.0.0">
    <path value="../../../common"/>

    <default name="spp" value="32"/>
    <default name="integrator" value="direct"/>

    <emitter type="directional">
        <vector name="direction" value="0,0,-1"/>
        <rgb name="irradiance" value="1.0"/>
    </emitter>

    <integrator type="moment">
        <integrator type="$integrator"/>
    </integrator>

    <sensor type="perspective">
        <transform name="to_world">
            <lookat origin="0,-5,1  "
                    target="0, 0,.5"
                    up    ="0, 0,1  "/>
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

    <bsdf id="diffuse_bsdf" type="diffuse">
        <rgb name="reflectance" value="1.0"/>
    </bsdf>

    <shape type="obj">
        <string name="filename" value="meshes/rectangle.obj"/>
        <ref id="diffuse_bsdf"/>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <scale value="0.1"/>
            <translate value="0,0,1"/>
        </transform>
        <ref id="diffuse_bsdf"/>
    </shape>
</scene>
