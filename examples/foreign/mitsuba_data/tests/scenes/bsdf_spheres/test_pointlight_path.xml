<scene version='2.0.0'>
    <path value="../../../common"/>

    <emitter type="point">
        <point name="position" x="-4" y="0.0" z="6.0"/>
        <rgb name="intensity" value="300"/>
    </emitter>

    <include filename="fragments/sphere_grid.xml"/>
</scene>
