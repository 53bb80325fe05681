<?xml version="1.0" encoding="utf-8"?>
<!-- A small test scene: every supported element once,
     in Mitsuba 3's own XML. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="fov_axis" value="smaller"/>

    <include filename="parts/materials.xml"/>

    <integrator type="path">
        <integer name="max_depth" value="6"/>
    </integrator>

    <sensor type="perspective" id="camera">
        <float name="fov" value="35"/>
        <string name="fov_axis" value="$fov_axis"/>
        <transform name="to_world">
            <lookat origin="0.5, 2, 6" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
            <integer name="seed" value="7"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="48"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <shape type="obj" id="triangle">
        <string name="filename" value="meshes/triangle.obj"/>
        <transform name="to_world">
            <scale value="0.5"/>
            <rotate y="1" angle="30"/>
            <translate x="-1" y="0.2" z="0.5"/>
        </transform>
        <ref id="plastic"/>
    </shape>

    <shape type="ply" id="quad">
        <string name="filename" value="meshes/quad.ply"/>
        <boolean name="face_normals" value="true"/>
        <transform name="to_world">
            <translate value="0 0 -1"/>
        </transform>
        <ref name="bsdf" id="gold"/>
    </shape>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale x="3" y="3" z="1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.8"/>
                <rgb name="color1" value="0.2, 0.3, 0.4"/>
                <transform name="to_uv">
                    <scale x="4" y="4"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <shape type="sphere" id="ball">
        <point name="center" x="0.5" y="0.6" z="0"/>
        <float name="radius" value="0.6"/>
        <ref id="glass"/>
    </shape>

    <shape type="cube" id="box">
        <transform name="to_world">
            <matrix value="0.3 0 0 1.2  0 0.3 0 0.3  0 0 0.3 -0.5  0 0 0 1"/>
        </transform>
        <ref id="wood"/>
    </shape>

    <shape type="cylinder" id="pillar">
        <float name="radius" value="0.1"/>
        <point name="p0" value="-1.5 0 -1"/>
        <point name="p1" value="-1.5 1 -1"/>
    </shape>

    <shape type="disk" id="lamp">
        <transform name="to_world">
            <scale value="0.4"/>
            <rotate x="1" angle="90"/>
            <translate y="2.5"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="5, 4.5, 4"/>
        </emitter>
    </shape>

    <emitter type="point">
        <point name="position" value="2 3 1"/>
        <rgb name="intensity" value="3"/>
    </emitter>

    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="-2 3 2" target="0 0 0"/>
        </transform>
        <float name="intensity" value="20"/>
        <float name="cutoff_angle" value="30"/>
    </emitter>

    <emitter type="directional">
        <vector name="direction" x="0" y="-1" z="-1"/>
        <spectrum name="irradiance" value="0.5"/>
    </emitter>

    <emitter type="constant">
        <rgb name="radiance" value="0.05"/>
    </emitter>
</scene>
