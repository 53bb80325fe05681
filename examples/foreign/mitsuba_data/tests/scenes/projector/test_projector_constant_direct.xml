<scene version="2.1.0">
    <path value="../../../common"/>

    <default name="spp" value="32"/>
    <default name="integrator" value="direct"/>

    <integrator type="moment">
        <integrator type="$integrator"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="170"/>

        <transform name="to_world">
            <lookat origin="0, 0, 1" target="0, 0, 0" up="0, 1, 0"/>
        </transform>

        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>

        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="48"/>
        </film>
    </sensor>

    <shape type="rectangle">
        <bsdf type="diffuse">
            <rgb name="reflectance" value="1"/>
        </bsdf>
        <transform name="to_world">
            <scale value="1000"/>
        </transform>
    </shape>

    <emitter type="projector">
        <float name="fov" value="165"/>

        <transform name="to_world">
            <lookat origin="0, 0, 1" target="0, 0, 0" up="0, 1, 0"/>
        </transform>

        <rgb name="irradiance" value="1"/>
    </emitter>
</scene>
