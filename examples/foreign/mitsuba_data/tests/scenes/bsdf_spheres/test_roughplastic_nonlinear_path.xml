<scene version='2.0.0'>
    <path value="../../../common"/>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <translate x="4" y="1.2" z="1.2"/>
        </transform>

        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.01"/>
            <string name="int_ior" value="bk7"/>
            <string name="ext_ior" value="air"/>

            <boolean name="nonlinear" value="true"/>

            <rgb name="diffuse_reflectance" value="0.02, 0.2, 0.1"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <translate x="4" y="-1.2" z="1.2"/>
        </transform>

        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.1"/>
            <string name="int_ior" value="bk7"/>
            <string name="ext_ior" value="air"/>

            <boolean name="nonlinear" value="true"/>

            <rgb name="diffuse_reflectance" value="0.02, 0.2, 0.1"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <translate x="4" y="1.2" z="-1.2"/>
        </transform>

        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="0.4"/>
            <string name="int_ior" value="bk7"/>
            <string name="ext_ior" value="air"/>

            <boolean name="nonlinear" value="true"/>

            <rgb name="diffuse_reflectance" value="0.02, 0.2, 0.1"/>
        </bsdf>
    </shape>

    <shape type="obj">
        <string name="filename" value="meshes/sphere.obj"/>
        <transform name="to_world">
            <translate x="4" y="-1.2" z="-1.2"/>
        </transform>

        <bsdf type="roughplastic">
            <string name="distribution" value="ggx"/>
            <float name="alpha" value="1.0"/>
            <string name="int_ior" value="bk7"/>
            <string name="ext_ior" value="air"/>

            <boolean name="nonlinear" value="true"/>

            <rgb name="diffuse_reflectance" value="0.02, 0.2, 0.1"/>
        </bsdf>
    </shape>


    <include filename="fragments/single_sphere.xml"/>
</scene>
