<scene version="2.1.0">
    <path value="../../common"/>

    <sampler type="multijitter" id="my_sampler">
        <integer name="sample_count" value="16"/>
    </sampler>

    <include filename="include/sampler_scene.xml"/>
</scene>
