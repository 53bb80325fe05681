// The three.js side of the harness: load one exported glTF, set three.js up as a linear,
// pixel-centre, float renderer, render it and send the floats back to render.mjs.
//
// Conventions (README "Validate your own renderer", docs/design.md "The three.js harness"):
// - WebGL2, one RGBA FloatType render target of width x height (the camera's extras), no MSAA:
//   the rasterizer shades one sample at each pixel centre ((i + 0.5, j + 0.5) in window
//   coordinates) of the triangles as it has snapped them (to 1 / 2^SUBPIXEL_BITS pixel: 1/16
//   under SwiftShader), NoToneMapping, linear output (a render target is written in the working
//   colour space, LinearSRGBColorSpace; renderer.outputColorSpace is set to it too).
// - Materials: MeshLambertMaterial (color = kd) or MeshPhongMaterial (color = kd,
//   specular = ks, shininess = n), from each material's extras.phong (GLTFLoader puts
//   extras into userData). A kd texture is the glTF's baseColorTexture (sRGB, as Mitsuba
//   reads an 8-bit bitmap), bilinear without mipmaps (Mitsuba's bitmap filter).
// - Lights: the KHR_lights_punctual lights GLTFLoader makes (PointLight / SpotLight with
//   distance = range or 0 and decay = 2, DirectionalLight), intensity 1:1. three.js's
//   distance falloff is 1 / max(d^2, 0.01) (getDistanceAttenuation): 1 / d^2 beyond 0.1.
//   A spot is I smoothstep(cos outer, cos inner, cos gamma).
// - Ambient: extras.ambient.ia is the project's Ia (L_a = Ia ka, radiance units). three.js's
//   AmbientLight of intensity A adds A * kd / pi (RE_IndirectDiffuse: irradiance *
//   BRDF_Lambert), so the harness lights the scene with A = pi * Ia; where a material's ka
//   differs from its (constant) kd, the rest, Ia (ka - kd), is added as emissive radiance.
// - Area lights: their emissive meshes show the radiance Le on the front side (CCW, or the
//   side extras.area_light.normal names), black behind. Their `center_lights` (the Phong
//   renderer's `center` strategy) become PointLights (decay 2, distance 0) of intensity I;
//   a cosine lobe, I max(0, ne.w) toward w, has no three.js light, so a small shader chunk
//   (lobeChunk) multiplies each such light by max(0, ne.w) (request.area_lights = 'none'
//   leaves them out).
// - No shadows (three.js's shadow maps are not a ray test): info.shadows = 'none'.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

class HarnessError extends Error {
	constructor( kind, reason ) {

		super( reason );
		this.kind = kind;

	}
}

const FAULTS = {
	// Every punctual light 2 % too bright (a fault the validation must reject).
	'intensity+2%': { lightScale: 1.02 },
	// BRDF_Lambert without its 1 / pi (the diffuse term pi times too bright).
	'no-1/pi': { shaderFault: true },
};

let renderer = null;
let gl = null;
let rendererString = '';

function makeRenderer() {

	const canvas = document.createElement( 'canvas' );
	canvas.width = 1;
	canvas.height = 1;
	document.body.appendChild( canvas );
	try {

		// three.js r163+ is WebGL2 only: the constructor throws without a WebGL2 context.
		renderer = new THREE.WebGLRenderer( {
			canvas, antialias: false, alpha: false, depth: true, stencil: false,
			premultipliedAlpha: false, preserveDrawingBuffer: false, precision: 'highp',
		} );

	} catch ( e ) {

		throw new HarnessError( 'webgl2', `no WebGL2 context in headless Chromium (${ e.message })` );

	}
	gl = renderer.getContext();
	if ( ! ( gl instanceof WebGL2RenderingContext ) ) {

		throw new HarnessError( 'webgl2', 'the context is not WebGL2' );

	}
	const info = gl.getExtension( 'WEBGL_debug_renderer_info' );
	rendererString = info ? gl.getParameter( info.UNMASKED_RENDERER_WEBGL ) : gl.getParameter( gl.RENDERER );
	renderer.setPixelRatio( 1 );
	renderer.toneMapping = THREE.NoToneMapping;
	renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
	renderer.shadowMap.enabled = false;
	renderer.sortObjects = true;

}

function floatTarget( width, height ) {

	return new THREE.WebGLRenderTarget( width, height, {
		type: THREE.FloatType, format: THREE.RGBAFormat, colorSpace: THREE.LinearSRGBColorSpace,
		depthBuffer: true, stencilBuffer: false, samples: 0, generateMipmaps: false,
		minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
	} );

}

function readTarget( target, width, height ) {

	// NaN first: readRenderTargetPixels only logs when it cannot read, so a read that did not
	// happen must not look like an image.
	const rgba = new Float32Array( width * height * 4 ).fill( NaN );
	while ( gl.getError() !== gl.NO_ERROR ) { /* drain earlier errors */ }
	renderer.readRenderTargetPixels( target, 0, 0, width, height, rgba );
	const error = gl.getError();
	if ( error !== gl.NO_ERROR ) {

		throw new HarnessError( 'float_target', `readPixels of the float render target failed (GL error 0x${ error.toString( 16 ) })` );

	}
	return rgba;

}

// WebGL2 and a float colour target that keeps values outside [0, 1] (EXT_color_buffer_float).
function probe() {

	if ( renderer === null ) makeRenderer();
	const result = { revision: THREE.REVISION, renderer: rendererString, webgl2: true };
	if ( ! renderer.extensions.has( 'EXT_color_buffer_float' ) ) {

		throw new HarnessError( 'float_target', 'EXT_color_buffer_float is missing: no float render targets in this WebGL2' );

	}
	const target = floatTarget( 1, 1 );
	try {

		renderer.setRenderTarget( target );
		renderer.setClearColor( new THREE.Color( 3.5, - 0.25, 1e5 ), 1 );
		renderer.clear();
		const status = gl.checkFramebufferStatus( gl.FRAMEBUFFER );
		if ( status !== gl.FRAMEBUFFER_COMPLETE ) {

			throw new HarnessError( 'float_target', `an RGBA32F render target is not complete (status 0x${ status.toString( 16 ) })` );

		}
		const px = readTarget( target, 1, 1 );
		if ( px[ 0 ] !== 3.5 || px[ 1 ] !== - 0.25 || px[ 2 ] !== 1e5 ) {

			throw new HarnessError( 'float_target', `the float render target does not keep floats: cleared to (3.5, -0.25, 1e5), read (${ px[ 0 ] }, ${ px[ 1 ] }, ${ px[ 2 ] })` );

		}

	} finally {

		renderer.setRenderTarget( null );
		target.dispose();

	}
	result.float_target = true;
	// The rasterizer snaps projected vertices to 1 / 2^SUBPIXEL_BITS pixel (compare/external/threejs.py).
	result.subpixel_bits = gl.getParameter( gl.SUBPIXEL_BITS );
	result.max_size = Math.min( gl.getParameter( gl.MAX_RENDERBUFFER_SIZE ), gl.getParameter( gl.MAX_TEXTURE_SIZE ) );
	return result;

}

function rgb( value, where ) {

	if ( ! Array.isArray( value ) || value.length !== 3 || ! value.every( ( x ) => typeof x === 'number' && Number.isFinite( x ) ) ) {

		throw new HarnessError( 'input', `${ where } must be three finite numbers, got ${ JSON.stringify( value ) }` );

	}
	return value;

}

function linearColor( [ r, g, b ] ) {

	// setRGB in LinearSRGBColorSpace (the working space) stores the numbers as given: no clamping.
	return new THREE.Color().setRGB( r, g, b, THREE.LinearSRGBColorSpace );

}

function findCamera( scene ) {

	const cameras = [];
	scene.traverse( ( o ) => {

		if ( o.isCamera ) cameras.push( o );

	} );
	if ( cameras.length === 0 ) throw new HarnessError( 'input', 'the glTF has no camera node' );
	return cameras;

}

function setUpCamera( camera, json ) {

	if ( ! camera.isPerspectiveCamera ) throw new HarnessError( 'input', 'the glTF camera is not perspective' );
	const extras = camera.userData;
	const width = extras.width;
	const height = extras.height;
	for ( const [ name, v ] of [ [ 'width', width ], [ 'height', height ] ] ) {

		if ( ! Number.isInteger( v ) || v < 1 ) {

			throw new HarnessError( 'input', `the camera's extras.${ name } must be a positive integer (the image size), got ${ JSON.stringify( v ) }` );

		}

	}
	// GLTFLoader takes aspectRatio || 1; the image is width x height, so the projection's
	// aspect must be width / height whatever the file says.
	const cameraDef = ( json.cameras || [] ).find( ( c ) => c.type === 'perspective' );
	const stated = cameraDef && cameraDef.perspective ? cameraDef.perspective.aspectRatio : undefined;
	if ( stated !== undefined && Math.abs( stated - width / height ) > 1e-6 * ( width / height ) ) {

		throw new HarnessError( 'input', `the camera's aspectRatio ${ stated } is not width / height = ${ width } / ${ height }` );

	}
	camera.aspect = width / height;
	camera.zoom = 1;
	camera.filmOffset = 0;
	camera.clearViewOffset();
	camera.updateProjectionMatrix();
	return { width, height, fov_deg_vertical: camera.fov, near: camera.near, far: camera.far, aspect: camera.aspect };

}

function sceneExtras( gltf ) {

	const json = gltf.parser.json;
	const fromScene = gltf.scene.userData || {};
	const fromAsset = ( json.asset && json.asset.extras ) || {};
	return { ambient: fromScene.ambient ?? fromAsset.ambient, environment: fromScene.environment ?? fromAsset.environment };

}

function lambertWithoutInvPi( shader ) {

	const common = THREE.ShaderChunk.common;
	const faulty = common.replace( 'return RECIPROCAL_PI * diffuseColor;', 'return diffuseColor;' );
	if ( faulty === common ) throw new HarnessError( 'internal', 'BRDF_Lambert not found in ShaderChunk.common (three.js changed)' );
	shader.fragmentShader = shader.fragmentShader.replace( '#include <common>', faulty );

}

// The cosine lobe of an area light's `center` light: three.js's point lights are isotropic,
// so the fragment shader multiplies point light i by max(0, ne_i.w), w = -l the direction
// from the light to the shaded point, ne_i (view space) in lcLobes[ i ].xyz where
// lcLobes[ i ].w = 1 (0: an isotropic light, factor 1). lcLobes follows three.js's order of
// pointLights[] (WebGLLights: the scene's visible lights in traversal order, stable-sorted
// by shadow and map, which no light here has).
const LOBE_PARS = `
#if NUM_POINT_LIGHTS > 0
uniform vec4 lcLobes[ NUM_POINT_LIGHTS ];
float lcLobeFactor( const in vec4 lobe, const in vec3 toLight ) {
	return lobe.w > 0.5 ? max( dot( lobe.xyz, - toLight ), 0.0 ) : 1.0;
}
#endif
`;
const POINT_LIGHT_CALL = 'getPointLightInfo( pointLight, geometryPosition, directLight );';

function lobeChunk( shader, lobes, begin ) {

	// returns lights_fragment_begin's text (``begin``) with the lobes applied
	if ( ! begin.includes( POINT_LIGHT_CALL ) ) throw new HarnessError( 'internal', 'getPointLightInfo call not found in lights_fragment_begin (three.js changed)' );
	shader.uniforms.lcLobes = { value: lobes };
	shader.fragmentShader = shader.fragmentShader
		.replace( '#include <lights_pars_begin>', `#include <lights_pars_begin>\n${ LOBE_PARS }` );
	return begin.replace( POINT_LIGHT_CALL,
		`${ POINT_LIGHT_CALL }\n\t\tdirectLight.color *= lcLobeFactor( lcLobes[ i ], directLight.direction );` );

}

// A material whose ka is not its kd texture: three.js's AmbientLight would add Ia times the
// texel; the fragment shader drops the ambient light's irradiance for it instead, and the
// project's Ia ka (ka constant) comes in as emissive radiance (buildMaterial).
const AMBIENT_CALL = 'vec3 irradiance = getAmbientLightIrradiance( ambientLightColor );';

function withoutAmbient( begin ) {

	// returns lights_fragment_begin's text (``begin``) without the ambient light's irradiance
	if ( ! begin.includes( AMBIENT_CALL ) ) throw new HarnessError( 'internal', 'the ambient irradiance call not found in lights_fragment_begin (three.js changed)' );
	return begin.replace( AMBIENT_CALL, 'vec3 irradiance = vec3( 0.0 );' );

}

function patchShaders( material, fault, lobes ) {

	const shaderFault = Boolean( fault && FAULTS[ fault ].shaderFault );
	const noAmbient = Boolean( material.userData.lcNoAmbient );
	if ( ! shaderFault && lobes === null && ! noAmbient ) return;
	material.onBeforeCompile = ( shader ) => {

		if ( shaderFault ) lambertWithoutInvPi( shader );
		// both rewrite lights_fragment_begin: one text, replaced once
		let begin = THREE.ShaderChunk.lights_fragment_begin;
		if ( noAmbient ) begin = withoutAmbient( begin );
		if ( lobes !== null ) begin = lobeChunk( shader, lobes, begin );
		if ( noAmbient || lobes !== null ) shader.fragmentShader = shader.fragmentShader.replace( '#include <lights_fragment_begin>', begin );

	};
	material.customProgramCacheKey = () => `lc:${ shaderFault ? 'no-1/pi' : '' }:${ lobes !== null ? 'lobes' : '' }:${ noAmbient ? 'no-ambient' : '' }`;

}

function addCenterLights( scene, mesh, area, unsupported ) {

	// Each `center` light of the area light: position (world), intensity (RGB, W/sr, the peak
	// of a lobe), cosine_lobe and normal. Shadows (shell_radius, ignores_own_shape) do not
	// apply: the harness renders no shadows.
	for ( const [ k, record ] of area.center_lights.entries() ) {

		const where = `area light "${ mesh.name }" center_lights[${ k }]`;
		const light = new THREE.PointLight( linearColor( rgb( record.intensity, `${ where }.intensity` ) ), 1, 0, 2 );
		light.position.fromArray( rgb( record.position, `${ where }.position` ) );
		light.name = `${ mesh.name }.center_lights[${ k }]`;
		if ( record.cosine_lobe ) {

			light.userData.lobe_normal = new THREE.Vector3( ...rgb( record.normal, `${ where }.normal` ) ).normalize();

		}
		scene.add( light );

	}
	if ( area.center_lights.some( ( r ) => r.shell_radius > 0 || r.ignores_own_shape ) ) {

		unsupported.push( `area light "${ mesh.name }": shadow rules of its center lights (shell_radius, ignores_own_shape) do not apply: no shadows` );

	}

}

function lobeUniforms( scene, camera ) {

	// In pointLights[] order; null where no point light has a lobe (no shader chunk then).
	const pointLights = [];
	scene.traverseVisible( ( o ) => {

		if ( o.isPointLight ) pointLights.push( o );

	} );
	if ( ! pointLights.some( ( o ) => o.userData.lobe_normal ) ) return null;
	const view = new THREE.Matrix3().setFromMatrix4( camera.matrixWorld.clone().invert() );
	return pointLights.map( ( o ) => {

		const n = o.userData.lobe_normal;
		return n ? new THREE.Vector4( ...n.clone().applyMatrix3( view ).normalize().toArray(), 1 ) : new THREE.Vector4( 0, 0, 0, 0 );

	} );

}

function buildMaterial( src, mesh, kind, ia, fault, unsupported ) {

	const name = src.name || mesh.name || '(unnamed)';
	const phong = src.userData && src.userData.phong;
	if ( ! phong || typeof phong !== 'object' ) {

		throw new HarnessError( 'input', `material "${ name }" has no extras.phong (kd, ks, shininess): not a lighting-compare export` );

	}
	const kd = rgb( phong.kd, `material "${ name }" extras.phong.kd` );
	const twosided = phong.twosided === undefined ? src.side === THREE.DoubleSide : Boolean( phong.twosided );
	const params = { side: twosided ? THREE.DoubleSide : THREE.FrontSide };
	const textured = Boolean( phong.kd_texture ) && Boolean( src.map );
	if ( phong.kd_texture && ! src.map ) {

		// A texture glTF cannot carry (a checkerboard, an EXR, a linear PNG): the export leaves
		// kd, the texture's mean, as the base colour.
		unsupported.push( `material "${ name }": kd texture ${ JSON.stringify( phong.kd_texture ) } is not a glTF baseColorTexture; rendered with kd = its mean ${ JSON.stringify( kd ) }` );

	}
	if ( textured ) {

		const map = src.map;
		map.colorSpace = THREE.SRGBColorSpace; // glTF base colour textures are sRGB-encoded
		map.minFilter = THREE.LinearFilter; // Mitsuba's bitmap: bilinear, no mipmaps
		map.magFilter = THREE.LinearFilter;
		map.generateMipmaps = false;
		map.needsUpdate = true;
		params.map = map;
		params.color = linearColor( [ 1, 1, 1 ] ); // kd is the texture (diffuseColor = color * texel)

	} else {

		params.color = linearColor( kd );

	}
	if ( kind === 'phong' ) {

		const ks = rgb( phong.ks, `material "${ name }" extras.phong.ks` );
		const n = phong.shininess;
		if ( typeof n !== 'number' || ! Number.isFinite( n ) || n < 0 ) {

			throw new HarnessError( 'input', `material "${ name }" extras.phong.shininess must be a finite number >= 0, got ${ JSON.stringify( n ) }` );

		}
		params.specular = linearColor( ks );
		params.shininess = n;

	}
	// Ambient: three.js adds A kd / pi with A = pi Ia, i.e. Ia kd; the project's term is
	// Ia ka, so the difference Ia (ka - kd) is emissive (constant kd only).
	let emissive = [ 0, 0, 0 ];
	let noAmbient = false;
	if ( ia !== null && phong.ka !== undefined && phong.ka !== null ) {

		const ka = rgb( phong.ka, `material "${ name }" extras.phong.ka` );
		// With a kd texture, ka is the texture where the export says so (ka_is_kd_texture).
		const differs = textured ? phong.ka_is_kd_texture === false : ka.some( ( k, c ) => Math.abs( k - kd[ c ] ) > 1e-7 );
		if ( differs && textured ) {

			// the ambient light dropped for this material (patchShaders), Ia ka as emission
			noAmbient = true;
			emissive = ka.map( ( k, c ) => ia[ c ] * k );

		} else if ( differs ) {

			emissive = ka.map( ( k, c ) => ia[ c ] * ( k - kd[ c ] ) );

		}

	}
	params.emissive = linearColor( emissive );
	const kt = phong.kt ?? 0;
	if ( kt > 0 ) {

		// The project's alpha model: (1 - kt) own colour over kt times what lies behind.
		params.transparent = true;
		params.opacity = 1 - kt;
		params.depthWrite = false;
		unsupported.push( `material "${ name }": kt = ${ kt } rendered as alpha blending (opacity 1 - kt), no refraction, no coloured shadows` );

	}
	const material = kind === 'phong' ? new THREE.MeshPhongMaterial( params ) : new THREE.MeshLambertMaterial( params );
	material.name = name;
	material.userData.lcNoAmbient = noAmbient;
	return material;

}

function emitterMeshes( mesh, src ) {

	// The area light's radiance Le: emissiveFactor * KHR_materials_emissive_strength, which
	// GLTFLoader puts in emissive and emissiveIntensity.
	const le = src.emissive.clone().multiplyScalar( src.emissiveIntensity ?? 1 );
	const front = new THREE.MeshBasicMaterial( { color: le, side: THREE.FrontSide } );
	const back = new THREE.MeshBasicMaterial( { color: linearColor( [ 0, 0, 0 ] ), side: THREE.BackSide } );
	const area = mesh.userData.area_light || ( mesh.parent && mesh.parent.userData.area_light ) || {};
	if ( Array.isArray( area.normal ) && mesh.geometry.index !== undefined ) {

		// The front is the side extras.area_light.normal points to: flip the two materials where
		// the first triangle's CCW normal (three.js's front face) points the other way.
		const pos = mesh.geometry.attributes.position;
		const idx = mesh.geometry.index;
		const i = idx ? [ idx.getX( 0 ), idx.getX( 1 ), idx.getX( 2 ) ] : [ 0, 1, 2 ];
		const [ a, b, c ] = i.map( ( k ) => new THREE.Vector3().fromBufferAttribute( pos, k ).applyMatrix4( mesh.matrixWorld ) );
		const ccw = new THREE.Vector3().crossVectors( b.clone().sub( a ), c.clone().sub( a ) );
		if ( ccw.dot( new THREE.Vector3( ...area.normal ) ) < 0 ) {

			front.side = THREE.BackSide;
			back.side = THREE.FrontSide;

		}

	}
	mesh.material = front;
	const behind = new THREE.Mesh( mesh.geometry, back );
	behind.name = `${ mesh.name } (back)`;
	return behind;

}

function setUpLights( scene, fault, unsupported ) {

	const lights = [];
	const scale = fault && FAULTS[ fault ].lightScale ? FAULTS[ fault ].lightScale : 1;
	scene.traverse( ( o ) => {

		if ( ! o.isLight ) return;
		const extras = o.userData || {};
		o.intensity *= scale;
		const record = { name: o.name, type: o.type, intensity: o.intensity, color: o.color.toArray() };
		if ( o.userData.lobe_normal ) record.cosine_lobe_normal = o.userData.lobe_normal.toArray();
		if ( o.isPointLight || o.isSpotLight ) {

			record.decay = o.decay;
			record.distance = o.distance;
			if ( o.distance !== 0 ) unsupported.push( `light "${ o.name }": glTF range ${ o.distance } gives three.js's window (1 - (d / range)^4)^2 on top of 1 / d^2` );
			if ( extras.attenuation ) unsupported.push( `light "${ o.name }": attenuation ${ JSON.stringify( extras.attenuation ) } (kc + kl d + kq d^2) has no three.js form; rendered with 1 / d^2` );

		}
		if ( o.isSpotLight ) {

			record.angle = o.angle;
			record.penumbra = o.penumbra;
			record.cone_cos = Math.cos( o.angle );
			record.penumbra_cos = Math.cos( o.angle * ( 1 - o.penumbra ) );
			if ( extras.falloff === 'opengl' ) unsupported.push( `light "${ o.name }": OpenGL falloff cos^e has no three.js form; rendered with smoothstep(cos outer, cos inner, cos gamma)` );

		}
		lights.push( record );

	} );
	return lights;

}

async function postPixels( token, rgb ) {

	const response = await fetch( `/result/${ token }`, { method: 'POST', body: rgb.buffer, headers: { 'Content-Type': 'application/octet-stream' } } );
	if ( ! response.ok ) throw new HarnessError( 'internal', `the harness server refused the pixels (${ response.status })` );

}

function disposeScene( scene ) {

	scene.traverse( ( o ) => {

		if ( o.geometry ) o.geometry.dispose();
		if ( o.material ) {

			for ( const m of Array.isArray( o.material ) ? o.material : [ o.material ] ) {

				if ( m.map ) m.map.dispose();
				m.dispose();

			}

		}

	} );

}

async function render( request ) {

	const t0 = performance.now();
	if ( renderer === null ) makeRenderer();
	const { url, token, material: kind, fault } = request;
	if ( kind !== 'lambert' && kind !== 'phong' ) throw new HarnessError( 'input', `material must be "lambert" or "phong", got ${ JSON.stringify( kind ) }` );
	if ( fault && ! ( fault in FAULTS ) ) throw new HarnessError( 'input', `unknown fault ${ JSON.stringify( fault ) } (known: ${ Object.keys( FAULTS ).join( ', ' ) })` );
	let gltf;
	try {

		gltf = await new GLTFLoader().loadAsync( url );

	} catch ( e ) {

		throw new HarnessError( 'input', `GLTFLoader cannot load the file: ${ e.message }` );

	}
	const t1 = performance.now();
	const json = gltf.parser.json;
	const scene = gltf.scene;
	scene.updateMatrixWorld( true );
	const unsupported = [];
	const cameras = findCamera( scene );
	if ( cameras.length > 1 ) unsupported.push( `${ cameras.length } cameras: the first is used` );
	const camera = cameras[ 0 ];
	const view = setUpCamera( camera, json );
	const extras = sceneExtras( gltf );
	let ia = null;
	let ambientLight = null;
	if ( extras.ambient && extras.ambient.ia !== undefined ) {

		ia = rgb( extras.ambient.ia, 'extras.ambient.ia' );
		if ( ia.some( ( x ) => x !== 0 ) ) {

			ambientLight = new THREE.AmbientLight( linearColor( ia.map( ( x ) => Math.PI * x ) ), 1 );
			scene.add( ambientLight );

		}

	}
	// A camera ray that misses everything sees the constant environments' radiance (their Le is
	// also in ambient.ia, the Phong renderer's ambient); an environment map is not drawn.
	const background = [ 0, 0, 0 ];
	const environment = extras.environment === undefined || extras.environment === null ? [] : extras.environment;
	if ( ! Array.isArray( environment ) ) throw new HarnessError( 'input', 'extras.environment must be a list of records' );
	for ( const [ k, record ] of environment.entries() ) {

		if ( record && record.type === 'constant' ) {

			rgb( record.radiance, `extras.environment[${ k }].radiance` ).forEach( ( x, c ) => {

				background[ c ] += x;

			} );

		} else {

			unsupported.push( `extras.environment[${ k }] (${ JSON.stringify( record && record.type ) }): not drawn; the background has the constant environments only` );

		}

	}
	scene.background = linearColor( background );
	const meshes = [];
	scene.traverse( ( o ) => {

		if ( o.isMesh ) meshes.push( o );

	} );
	let emitters = 0;
	const shaded = [];
	const areaLights = request.area_lights || 'center';
	if ( areaLights !== 'center' && areaLights !== 'none' ) throw new HarnessError( 'input', `area_lights must be "center" or "none", got ${ JSON.stringify( areaLights ) }` );
	for ( const mesh of meshes ) {

		const src = mesh.material;
		const isEmitter = ( mesh.userData.area_light || ( mesh.parent && mesh.parent.userData.area_light ) || ( src.emissive && ( src.emissive.r > 0 || src.emissive.g > 0 || src.emissive.b > 0 ) ) );
		if ( isEmitter ) {

			mesh.add( emitterMeshes( mesh, src ) ); // a child: the mesh's own transform
			emitters += 1;
			const area = mesh.userData.area_light || ( mesh.parent && mesh.parent.userData.area_light );
			if ( area && Array.isArray( area.center_lights ) && area.center_lights.length > 0 ) {

				if ( areaLights === 'center' ) addCenterLights( scene, mesh, area, unsupported );
				else unsupported.push( `area light "${ mesh.name }": its ${ area.center_lights.length } center light(s) left out (area_lights = "none")` );

			}

		} else {

			mesh.material = buildMaterial( src, mesh, kind, ia, fault, unsupported );
			shaded.push( mesh.material );

		}
		src.dispose();

	}
	const lights = setUpLights( scene, fault, unsupported );
	const lobes = lobeUniforms( scene, camera );
	for ( const material of shaded ) patchShaders( material, fault, lobes );
	renderer.setSize( view.width, view.height, false );
	const target = floatTarget( view.width, view.height );
	let rgba, tSetUp, tCompiled;
	try {

		renderer.setRenderTarget( target );
		renderer.setClearColor( linearColor( background ), 1 );
		tSetUp = performance.now();
		renderer.compile( scene, camera ); // apart, to time the shader compile
		tCompiled = performance.now();
		renderer.render( scene, camera );
		rgba = readTarget( target, view.width, view.height );

	} finally {

		renderer.setRenderTarget( null );
		target.dispose();
		disposeScene( scene );

	}
	const t2 = performance.now();
	// Drop alpha; rows stay bottom-to-top (WebGL's order, which is also PFM's).
	const count = view.width * view.height;
	const out = new Float32Array( count * 3 );
	for ( let p = 0; p < count; p ++ ) {

		out[ 3 * p ] = rgba[ 4 * p ];
		out[ 3 * p + 1 ] = rgba[ 4 * p + 1 ];
		out[ 3 * p + 2 ] = rgba[ 4 * p + 2 ];

	}
	await postPixels( token, out );
	return {
		revision: THREE.REVISION, renderer: rendererString, width: view.width, height: view.height,
		camera: view, canvas: [ renderer.domElement.width, renderer.domElement.height ],
		material: kind, fault: fault || null, meshes: meshes.length, emitters, lights,
		ambient: ambientLight ? { ia, ambient_light: ambientLight.color.toArray() } : null,
		background, unsupported, shadows: 'none',
		ms: { load: t1 - t0, set_up: tSetUp - t1, compile: tCompiled - tSetUp, render_and_read: t2 - tCompiled },
	};

}

async function guarded( fn, arg ) {

	try {

		return { ok: true, result: await fn( arg ) };

	} catch ( e ) {

		return { ok: false, kind: e.kind || 'internal', reason: e.kind ? e.message : `${ e.name }: ${ e.message }` };

	}

}

window.harness = {
	probe: () => guarded( probe ),
	render: ( request ) => guarded( render, request ),
};
