#!/usr/bin/env node
// Render a lighting-compare glTF export with three.js in headless Chromium to a float image.
//
//   node render.mjs SCENE.gltf OUT.pfm [--material lambert|phong] [--area-lights center|none]
//                   [--fault NAME] [--timeout S] [--chromium PATH]
//   node render.mjs --serve [--chromium PATH]
//
// One-shot: renders SCENE.gltf and writes OUT.pfm, a standard PFM ("PF": RGB float32,
// little-endian (scale -1.0), rows from the bottom of the image up, which is WebGL's
// readPixels order), then prints one JSON line ({"ok": true, "result": {...}} or
// {"ok": false, "kind": ..., "reason": ...}). Exit 0 on success, 3 when this machine cannot
// run the harness (npm packages, Chromium, WebGL2, float render targets), 4 for bad input, 5 on a time-out,
// 1 otherwise.
// --serve: one browser for many renders (compare/external/threejs.py's ThreejsHarness):
// prints {"ok": true, "ready": {...}} once the page has WebGL2 and a float target, then reads
// one JSON request a line on stdin ({"gltf", "out", "material", "area_lights", "fault",
// "timeout_s"}) and
// answers each with one JSON line on stdout.
//
// Nothing comes from the network: three.js is served from this folder's node_modules by an
// HTTP server on 127.0.0.1 (an ephemeral port) that serves only the page, three.js, the
// folder of the glTF being rendered, and takes the pixels back by POST.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import readline from 'node:readline';
import { fileURLToPath } from 'node:url';

const HERE = path.dirname( fileURLToPath( import.meta.url ) );
const THREE_ROOT = path.join( HERE, 'node_modules', 'three' );
const PAGE_FILES = { 'harness.html': 'text/html', 'harness.js': 'text/javascript' };
const TYPES = {
	'.js': 'text/javascript', '.mjs': 'text/javascript', '.html': 'text/html', '.json': 'application/json',
	'.gltf': 'model/gltf+json', '.glb': 'model/gltf-binary', '.bin': 'application/octet-stream',
	'.png': 'image/png', '.jpg': 'image/jpeg', '.jpeg': 'image/jpeg', '.webp': 'image/webp',
};
// Headless Chromium as root without a GPU: no sandbox, nothing from the network, WebGL2 on
// ANGLE's SwiftShader (CPU) backend. Playwright adds --headless and a fresh --user-data-dir
// (a new temporary profile for each launch; it refuses --user-data-dir in args).
const CHROMIUM_ARGS = [
	'--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
	'--disable-background-networking', '--disable-component-update', '--disable-sync',
	'--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
];
const EXIT = { ok: 0, packages: 3, chromium: 3, webgl2: 3, float_target: 3, input: 4, usage: 4, timeout: 5 };

class HarnessError extends Error {
	constructor( kind, reason ) {

		super( reason );
		this.kind = kind;

	}
}

function reply( message ) {

	process.stdout.write( JSON.stringify( message ) + '\n' );

}

function parseArgs( argv ) {

	const opts = { material: 'lambert', fault: null, area_lights: 'center', timeout_s: 60, chromium: '/usr/bin/chromium', serve: false, positional: [] };
	for ( let i = 0; i < argv.length; i ++ ) {

		const a = argv[ i ];
		const value = () => {

			if ( i + 1 >= argv.length ) throw new HarnessError( 'usage', `${ a } needs a value` );
			return argv[ ++ i ];

		};
		if ( a === '--serve' ) opts.serve = true;
		else if ( a === '--material' ) opts.material = value();
		else if ( a === '--fault' ) opts.fault = value();
		else if ( a === '--area-lights' ) opts.area_lights = value();
		else if ( a === '--timeout' ) opts.timeout_s = Number( value() );
		else if ( a === '--chromium' ) opts.chromium = value();
		else if ( a.startsWith( '--' ) ) throw new HarnessError( 'usage', `unknown option ${ a }` );
		else opts.positional.push( a );

	}
	if ( ! ( opts.timeout_s > 0 ) ) throw new HarnessError( 'usage', '--timeout must be a positive number of seconds' );
	if ( ! opts.serve && opts.positional.length !== 2 ) throw new HarnessError( 'usage', 'usage: node render.mjs SCENE.gltf OUT.pfm [--material lambert|phong] [--area-lights center|none] [--fault NAME] [--timeout S] [--chromium PATH]' );
	return opts;

}

// A file under root, or null where the request leaves it (no "..", no absolute paths).
function confined( root, rel ) {

	let decoded;
	try {

		decoded = decodeURIComponent( rel );

	} catch {

		return null;

	}
	const full = path.resolve( root, decoded );
	return full.startsWith( root + path.sep ) ? full : null;

}

function startServer( state ) {

	const server = http.createServer( ( req, res ) => {

		const url = new URL( req.url, 'http://127.0.0.1' );
		const [ , top, ...rest ] = url.pathname.split( '/' );
		const send = ( status, body, type = 'text/plain' ) => {

			res.writeHead( status, { 'Content-Type': type, 'Cache-Control': 'no-store' } );
			res.end( body );

		};
		if ( req.method === 'POST' && top === 'result' ) {

			const waiter = state.results.get( rest[ 0 ] );
			if ( ! waiter ) return send( 404, 'no such render' );
			const chunks = [];
			req.on( 'data', ( c ) => chunks.push( c ) );
			req.on( 'end', () => {

				waiter( Buffer.concat( chunks ) );
				send( 200, 'ok' );

			} );
			return;

		}
		if ( req.method !== 'GET' ) return send( 405, 'GET only' );
		let file = null;
		if ( top === 'harness' && rest.length === 1 && rest[ 0 ] in PAGE_FILES ) file = path.join( HERE, rest[ 0 ] );
		else if ( top === 'three' ) file = confined( THREE_ROOT, rest.join( '/' ) );
		else if ( top === 'scene' && state.scenes.has( rest[ 0 ] ) ) file = confined( state.scenes.get( rest[ 0 ] ), rest.slice( 1 ).join( '/' ) );
		if ( file === null ) return send( 404, `not served: ${ url.pathname }` );
		fs.readFile( file, ( err, data ) => {

			if ( err ) return send( 404, `${ url.pathname }: ${ err.code }` );
			send( 200, data, TYPES[ path.extname( file ).toLowerCase() ] || 'application/octet-stream' );

		} );

	} );
	return new Promise( ( resolve, reject ) => {

		server.on( 'error', reject );
		server.listen( 0, '127.0.0.1', () => resolve( server ) );

	} );

}

function withTimeout( promise, seconds, what ) {

	let timer;
	const limit = new Promise( ( _, reject ) => {

		timer = setTimeout( () => reject( new HarnessError( 'timeout', `${ what } took longer than ${ seconds } s` ) ), seconds * 1000 );

	} );
	return Promise.race( [ promise, limit ] ).finally( () => clearTimeout( timer ) );

}

async function openBrowser( opts, state ) {

	if ( ! fs.existsSync( path.join( THREE_ROOT, 'package.json' ) ) ) {

		throw new HarnessError( 'packages', `three.js is not installed in ${ THREE_ROOT } (run: cd ${ HERE } && npm ci)` );

	}
	if ( ! fs.existsSync( opts.chromium ) ) throw new HarnessError( 'chromium', `no Chromium at ${ opts.chromium } (Debian: apt-get install chromium)` );
	let browser;
	try {

		state.t0 = performance.now();
		browser = await chromium.launch( { executablePath: opts.chromium, headless: true, args: CHROMIUM_ARGS, timeout: opts.timeout_s * 1000 } );
		state.tLaunched = performance.now();

	} catch ( e ) {

		throw new HarnessError( 'chromium', `Chromium (${ opts.chromium }) did not start: ${ e.message.split( '\n' )[ 0 ] }` );

	}
	try {

		return await openPage( browser, opts, state );

	} catch ( e ) {

		await browser.close().catch( () => {} ); // else Chromium keeps Node alive
		throw e;

	}

}

async function openPage( browser, opts, state ) {

	const page = await browser.newPage();
	state.console = [];
	page.on( 'console', ( m ) => {

		// SwiftShader's "GPU stall due to ReadPixels" is a performance note on every read-back.
		if ( ( m.type() === 'error' || m.type() === 'warning' ) && ! m.text().includes( 'GPU stall due to ReadPixels' ) ) {

			state.console.push( `${ m.type() }: ${ m.text() }` );

		}

	} );
	page.on( 'pageerror', ( e ) => state.console.push( `pageerror: ${ e.message }` ) );
	await page.goto( `http://127.0.0.1:${ state.server.address().port }/harness/harness.html` );
	try {

		await page.waitForFunction( () => window.harness !== undefined, null, { timeout: opts.timeout_s * 1000 } );

	} catch ( e ) {

		throw new HarnessError( 'chromium', `the harness page did not load three.js: ${ state.console.join( '; ' ) || e.message.split( '\n' )[ 0 ] }` );

	}
	const probe = await page.evaluate( () => window.harness.probe() );
	if ( ! probe.ok ) throw new HarnessError( probe.kind, probe.reason );
	const ms = { launch: state.tLaunched - state.t0, page: performance.now() - state.tLaunched };
	return { browser, page, ready: { ...probe.result, chromium: browser.version(), chromium_path: opts.chromium, ms } };

}

function writePfm( file, width, height, pixels ) {

	// PFM: "PF\n<w> <h>\n<scale>\n", a negative scale meaning little-endian, then the rows of
	// RGB float32 from the bottom row up (the order readPixels returns them in).
	const header = Buffer.from( `PF\n${ width } ${ height }\n-1.0\n`, 'ascii' );
	const tmp = `${ file }.tmp-${ process.pid }`;
	fs.writeFileSync( tmp, Buffer.concat( [ header, pixels ] ) );
	fs.renameSync( tmp, file );

}

async function renderOne( session, state, request ) {

	const gltf = path.resolve( request.gltf );
	if ( ! fs.existsSync( gltf ) ) throw new HarnessError( 'input', `${ gltf }: no such file` );
	const token = String( ++ state.counter );
	state.scenes.set( token, path.dirname( gltf ) );
	const received = new Promise( ( resolve ) => state.results.set( token, resolve ) );
	state.console.length = 0;
	try {

		const work = session.page.evaluate( ( r ) => window.harness.render( r ), {
			url: `/scene/${ token }/${ encodeURIComponent( path.basename( gltf ) ) }`, token,
			material: request.material || 'lambert', fault: request.fault || null, area_lights: request.area_lights || 'center',
		} );
		const answer = await withTimeout( work, request.timeout_s || 60, `rendering ${ gltf }` );
		if ( ! answer.ok ) {

			const detail = state.console.length ? ` (browser console: ${ state.console.slice( 0, 5 ).join( '; ' ) })` : '';
			throw new HarnessError( answer.kind, answer.reason + detail );

		}
		const info = answer.result;
		const pixels = await withTimeout( received, 10, 'receiving the pixels' );
		const expected = info.width * info.height * 3 * 4;
		if ( pixels.length !== expected ) throw new HarnessError( 'internal', `received ${ pixels.length } bytes of pixels, expected ${ expected }` );
		writePfm( path.resolve( request.out ), info.width, info.height, pixels );
		info.console = [ ...state.console ];
		return info;

	} finally {

		state.scenes.delete( token );
		state.results.delete( token );

	}

}

async function main() {

	let opts;
	try {

		opts = parseArgs( process.argv.slice( 2 ) );

	} catch ( e ) {

		reply( { ok: false, kind: e.kind, reason: e.message } );
		return EXIT.usage;

	}
	const state = { scenes: new Map(), results: new Map(), counter: 0, console: [] };
	state.server = await startServer( state );
	let session = null;
	try {

		session = await withTimeout( openBrowser( opts, state ), opts.timeout_s, 'starting Chromium' );
		if ( ! opts.serve ) {

			const [ gltf, out ] = opts.positional;
			const result = await renderOne( session, state, { gltf, out, material: opts.material, fault: opts.fault, area_lights: opts.area_lights, timeout_s: opts.timeout_s } );
			reply( { ok: true, result: { ...result, ready: session.ready } } );
			return EXIT.ok;

		}
		reply( { ok: true, ready: session.ready } );
		const lines = readline.createInterface( { input: process.stdin, terminal: false } );
		for await ( const line of lines ) {

			if ( ! line.trim() ) continue;
			let request;
			try {

				request = JSON.parse( line );

			} catch ( e ) {

				reply( { ok: false, kind: 'usage', reason: `a request must be one JSON object a line: ${ e.message }` } );
				continue;

			}
			try {

				reply( { ok: true, result: await renderOne( session, state, request ) } );

			} catch ( e ) {

				reply( { ok: false, kind: e.kind || 'internal', reason: e.message } );
				if ( e.kind === 'timeout' ) return EXIT.timeout; // the page may still be busy

			}

		}
		return EXIT.ok;

	} catch ( e ) {

		reply( { ok: false, kind: e.kind || 'internal', reason: e.message } );
		return EXIT[ e.kind ] ?? 1;

	} finally {

		if ( session ) await session.browser.close().catch( () => {} );
		state.server.close();

	}

}

// exit() rather than waiting for the event loop: a browser that a time-out left starting would
// keep Node alive (Playwright ends the browsers it launched when Node exits; stdout writes to a
// pipe or file are synchronous on Linux, so the reply is out).
process.exit( await main() );
