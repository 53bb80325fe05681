<scene version="2.1.0">
    <path value="../../common"/>

    <emitter type="constant">
        <rgb name="radiance" value="0.1"/>
    </emitter>

    <emitter type="spot">
        <rgb name="intensity" value="200.0" />
        <float name="cutoff_angle" value="20" />
        <texture name="texture" type="bitmap">
            <string name="filename" value="textures/noise_01.jpg" />
        </texture>
        <transform name="to_world">
            <lookat origin="3.0, 0.0, 5.0" target="0.0, 0.0, 0.0" up="-1, 0, 0" />
        </transform>
    </emitter>

    <include filename="include/emitter_scene.xml"/>
</scene>
