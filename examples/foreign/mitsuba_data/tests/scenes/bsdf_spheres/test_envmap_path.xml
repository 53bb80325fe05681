<scene version='2.0.0'>
    <path value="../../../common"/>

    <emitter type="envmap">
		<string name="filename" value="textures/museum.exr"/>
	</emitter>

    <include filename="fragments/sphere_grid.xml"/>
</scene>
