// The viewer in a real browser (Debian's chromium, headless, driven by playwright-core): medmeshd
// serves the page, the page uploads a fixture as a job, and the result must be drawn (DOM marker set
// by app.js), its stats must equal the job's stats from the API, the canvas must not be blank, and
// no Content-Security-Policy violation may occur. Run twice: same origin (mask input) and with the
// API on a second medmeshd (another port, so another origin: CORS and CSP connect-src; mesh input).
// Usage: node viewer_test.mjs MEDMESHD SOURCE_DIR OUT_DIR
import { spawn } from 'node:child_process';
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';

const [medmeshd, sourceDir, outDir] = process.argv.slice(2);
const require = createRequire(path.join(sourceDir, 'web', 'package.json'));
const { chromium } = require('playwright-core');

const started = Date.now();
const failures = [];
const check = (ok, message) => {
  if (!ok) failures.push(message);
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${message}`);
};

function freePort() {
  return new Promise((resolve, reject) => {
    const server = net.createServer();
    server.listen(0, '127.0.0.1', () => {
      const { port } = server.address();
      server.close(() => resolve(port));
    });
    server.on('error', reject);
  });
}

const children = [];
const servers = [];
const tempDirs = [];
async function startServer(name, port, args) {
  const dir = mkdtempSync(path.join(os.tmpdir(), `medmesh-web-${name}-`));
  tempDirs.push(dir);
  const portFile = path.join(dir, 'port');
  const child = spawn(medmeshd, ['--host', '127.0.0.1', '--port', String(port), '--port-file', portFile, ...args],
    { stdio: ['ignore', 'pipe', 'pipe'] });
  let output = '';
  child.stdout.on('data', (d) => { output += d; });
  child.stderr.on('data', (d) => { output += d; });
  children.push(child);
  servers.push({ name, output: () => output });
  const until = Date.now() + 30000;
  while (!existsSync(portFile)) {
    if (child.exitCode !== null || Date.now() > until) throw new Error(`medmeshd ${name} did not start:\n${output}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

async function openViewer(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1400, height: 800 } });
  const consoleMessages = [];
  page.on('console', (m) => consoleMessages.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => consoleMessages.push(`pageerror: ${e.message}`));
  await page.addInitScript(() => {
    window.__cspViolations = [];
    document.addEventListener('securitypolicyviolation',
      (e) => window.__cspViolations.push(`${e.violatedDirective} blocked ${e.blockedURI}`));
  });
  const response = await page.goto(url);
  return { page, response, consoleMessages };
}

// Uploads `fixture`, waits for the result and checks what the page shows against the API.
async function viewerRun(browser, label, pageUrl, apiOrigin, fixture, screenshot) {
  const { page, response, consoleMessages } = await openViewer(browser, pageUrl);
  const csp = response.headers()['content-security-policy'] ?? '';
  check(csp.includes("'wasm-unsafe-eval'") && csp.includes('worker-src blob:') && /'sha256-[A-Za-z0-9+/=]+'/.test(csp),
    `${label}: the page has the CSP with wasm, blob workers and the import map's hash`);
  await page.waitForSelector('body[data-ready=true]', { timeout: 15000 });
  await page.setInputFiles('#file', fixture);
  await page.click('#submit');
  // Generous for sanitizer builds on a loaded CI machine; a Release build takes a few seconds.
  await page.waitForSelector('body[data-result=drawn], body[data-result=failed]', { timeout: 150000 });
  const state = await page.evaluate(() => document.body.dataset.result);
  const status = await page.textContent('#status');
  check(state === 'drawn', `${label}: the result is drawn (status: ${status})`);
  const shown = Object.fromEntries(await page.$$eval('#stats dd', (dds) => dds.map((d) => [d.dataset.stat, d.textContent])));
  const jobId = await page.evaluate(() => document.body.dataset.jobId);
  const job = await (await fetch(`${apiOrigin}/v1/jobs/${jobId}`)).json();
  const stats = job.stats ?? {};
  check(Number(shown.faces) > 0 && Number(shown.faces) === stats.faces,
    `${label}: faces shown (${shown.faces}) = the job's (${stats.faces})`);
  check(Number(shown.vertices) === stats.vertices, `${label}: vertices shown (${shown.vertices}) = the job's (${stats.vertices})`);
  check(shown.volume_before === stats.volume_before?.toFixed(1) && shown.volume_after === stats.volume_after?.toFixed(1),
    `${label}: volumes shown (${shown.volume_before} → ${shown.volume_after}) = the job's`);
  check(shown.seconds === stats.seconds?.toFixed(2), `${label}: time shown (${shown.seconds} s) = the job's`);
  const downloads = await page.$$eval('#downloads a', (as) => as.map((a) => a.download.split('.').pop()));
  check(['drc', 'stl', 'ply'].every((e) => downloads.includes(e)), `${label}: downloads offered: ${downloads.join(', ')}`);
  // Both panes drawn: count pixels that are not the white background in each half.
  const paintedHalves = () => page.evaluate(() => {
    const gl = document.getElementById('canvas');
    const copy = document.createElement('canvas');
    copy.width = gl.width;
    copy.height = gl.height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(gl, 0, 0);
    const { data } = ctx.getImageData(0, 0, copy.width, copy.height);
    const halves = [0, 0];
    for (let y = 0; y < copy.height; ++y)
      for (let x = 0; x < copy.width; ++x) {
        const i = 4 * (y * copy.width + x);
        if (data[i] < 245 || data[i + 1] < 245 || data[i + 2] < 245) halves[x < copy.width / 2 ? 0 : 1] += 1;
      }
    return halves.map((n) => n / (copy.width * copy.height / 2));
  });
  const painted = await paintedHalves();
  check(painted[0] > 0.01 && painted[1] > 0.01,
    `${label}: canvas not blank (input pane ${(100 * painted[0]).toFixed(1)} %, result pane ${(100 * painted[1]).toFixed(1)} % painted)`);
  await page.check('#distance');
  const legend = await page.textContent('#legend');
  check(/mm/.test(legend), `${label}: colour by distance: "${legend}"`);
  await page.screenshot({ path: screenshot });
  console.log(`screenshot: ${screenshot}`);
  // The result alone, flat-shaded wireframe: it fills the canvas, both halves.
  await page.selectOption('#view', 'result');
  await page.uncheck('#smooth');
  await page.check('#wireframe');
  const single = await paintedHalves();
  check(single[0] > 0.01 && single[1] > 0.01, `${label}: result alone, flat wireframe, is drawn across the canvas`);
  const violations = await page.evaluate(() => window.__cspViolations);
  const cspConsole = consoleMessages.filter((m) => /Content Security Policy|Refused to/i.test(m));
  check(violations.length === 0 && cspConsole.length === 0,
    `${label}: no CSP violation ${JSON.stringify([...violations, ...cspConsole])}`);
  const errors = consoleMessages.filter((m) => m.startsWith('error') || m.startsWith('pageerror'));
  check(errors.length === 0, `${label}: no console error ${JSON.stringify(errors)}`);
  await page.close();
  return jobId;
}

let browser;
try {
  const [pagePort, apiPort] = [await freePort(), await freePort()];
  const pageOrigin = `http://127.0.0.1:${pagePort}`;
  const apiOrigin = `http://127.0.0.1:${apiPort}`;
  // The API server allows the page's origin; the page server lets the page connect to the API.
  await startServer('api', apiPort, ['--cors-origin', pageOrigin]);
  await startServer('page', pagePort, ['--web-api-origin', apiOrigin]);
  browser = await chromium.launch({
    executablePath: process.env.MEDMESH_CHROMIUM ?? '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-background-networking', '--disable-dev-shm-usage', '--use-angle=swiftshader',
      '--enable-unsafe-swiftshader'],
  });

  await viewerRun(browser, 'same origin, mask', `${pageOrigin}/`, pageOrigin,
    path.join(sourceDir, 'examples', 'blob_coarse_mask.nii.gz'), path.join(outDir, 'web_viewer_mask.png'));

  const crossJob = await viewerRun(browser, 'API on another origin, mesh', `${pageOrigin}/?api=${apiOrigin}`, apiOrigin,
    path.join(sourceDir, 'examples', 'blob_reference.drc'), path.join(outDir, 'web_viewer_cors.png'));
  check((await fetch(`${apiOrigin}/v1/jobs/${crossJob}`)).status === 200 &&
    (await fetch(`${pageOrigin}/v1/jobs/${crossJob}`)).status === 404,
  'cross-origin: the job ran on the API server, not on the page server');

  // An origin the API server does not list gets no CORS grant (the browser then blocks the read).
  const refused = await fetch(`${apiOrigin}/v1/models`, { headers: { Origin: 'http://127.0.0.1:1' } });
  check(!refused.headers.has('access-control-allow-origin') && refused.headers.get('vary') === 'Origin',
    'CORS: an unlisted origin gets no Access-Control-Allow-Origin, and Vary: Origin');
} catch (error) {
  failures.push(String(error?.stack ?? error));
  console.log(`FAIL ${error?.stack ?? error}`);
} finally {
  if (browser) await browser.close();
  for (const c of children) c.kill('SIGKILL');
  for (const d of tempDirs) rmSync(d, { recursive: true, force: true });
}
if (failures.length)
  for (const s of servers) console.log(`--- medmeshd ${s.name} log (tail):\n${s.output().split('\n').slice(-15).join('\n')}`);
console.log(`${failures.length ? 'FAILED' : 'passed'} in ${((Date.now() - started) / 1000).toFixed(1)} s`);
process.exit(failures.length ? 1 : 0);
