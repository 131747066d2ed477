// The web viewer in headless Chromium (Debian's /usr/bin/chromium), driven by playwright-core,
// against a real server that a real agent is feeding (tests/integration/test_web_viewer.sh starts both).
// Checks: the session appears in the list; the live pose counter advances; the canvas shows a
// map (pixels of a screenshot differ from the background); an unknown session shows an error;
// and the frame rate while orbiting the map (reported; a floor only catches a hung page).
// Usage: node viewer.test.mjs BASE_URL SESSION ARTIFACT_DIR
import { chromium } from 'playwright-core';
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';

const [base, session, artifacts] = process.argv.slice(2);
if (!artifacts) {
  console.error('usage: node viewer.test.mjs BASE_URL SESSION ARTIFACT_DIR');
  process.exit(2);
}
mkdirSync(artifacts, { recursive: true });
let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  // Root in a container needs --no-sandbox; WebGL runs on SwiftShader (no GPU here).
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
});
try {
  // The server's certificate is from a test CA the browser does not know.
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 }, ignoreHTTPSErrors: true });
  const page = await context.newPage();
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));

  // 0. Sign in (a server with tokens): the form, then the cookie does the rest.
  await page.goto(`${base}/`);
  if (process.env.VIEWER_TOKEN) {
    await page.locator('#login').waitFor({ state: 'visible', timeout: 20000 });
    await page.fill('#login-token', 'slt_wrong');
    await page.click('#login button');
    await page.locator('#login-error').filter({ hasText: /./ }).waitFor({ timeout: 10000 });
    check(true, `a wrong token is refused ("${(await page.textContent('#login-error')).trim()}")`);
    await page.fill('#login-token', process.env.VIEWER_TOKEN);
    await page.click('#login button');
    await page.waitForFunction(() => document.getElementById('whoami').textContent.includes('tenant'),
      null, { timeout: 20000 });
    check(true, `signed in as ${(await page.textContent('#whoami')).trim()}`);
    const cookies = await context.cookies();
    check(cookies.some((c) => c.name === 'sightline_token' && c.httpOnly),
      'the token is kept in an HttpOnly cookie');
    consoleErrors.length = 0;  // the 401s before signing in are expected
  }

  // 1. The session list.
  await page.goto(`${base}/`);
  const link = page.locator(`#session-list a[data-session="${session}"]`);
  await link.waitFor({ timeout: 20000 });
  check(await link.isVisible(), `session '${session}' is listed`);
  await page.screenshot({ path: join(artifacts, 'sessions.png') });

  // 2. The session: live poses, the map, the health panel.
  await link.click();
  await page.waitForURL(/\?session=/);
  await page.waitForFunction(() => window.sightlineViewer && window.sightlineViewer.poses > 0,
    null, { timeout: 30000 });
  const first = await page.evaluate(() => window.sightlineViewer.poses);
  await page.waitForFunction((n) => window.sightlineViewer.poses >= n + 3, first, { timeout: 30000 });
  const later = await page.evaluate(() => window.sightlineViewer.poses);
  const shown = Number(await page.textContent('#pose-count'));
  check(later > first && shown >= later - 1, `the pose counter advances (${first} -> ${later}, shown ${shown})`);
  await page.waitForFunction(() => window.sightlineViewer.triangles > 0, null, { timeout: 30000 });
  const icp = await page.textContent('#h-icp');
  check(/ms/.test(icp), `the health panel shows the ICP time (${icp.trim()})`);
  await page.waitForTimeout(1500);  // let the camera settle on the map
  const shot = await page.locator('#canvas-host canvas').screenshot({ path: join(artifacts, 'map.png') });
  // Count screenshot pixels that differ from the background colour (#f4f5f7) and from the grid.
  const painted = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width;
    c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let map = 0;
    for (let i = 0; i < d.length; i += 4) {
      const [r, gr, bl] = [d[i], d[i + 1], d[i + 2]];
      // The map's blue-grey shading: blue clearly above red, unlike the grey grid and background.
      if (bl - r > 12 && Math.abs(r - 0xf4) + Math.abs(gr - 0xf5) + Math.abs(bl - 0xf7) > 30) map++;
    }
    return { map, total: d.length / 4 };
  }, shot.toString('base64'));
  check(painted.map > painted.total * 0.02,
    `the canvas shows the map (${painted.map} of ${painted.total} pixels, ${(100 * painted.map / painted.total).toFixed(1)} %)`);

  // 3. Frame rate while orbiting (SwiftShader: software WebGL on this CPU).
  const box = await page.locator('#canvas-host canvas').boundingBox();
  const triangles = await page.evaluate(() => window.sightlineViewer.triangles);
  const before = await page.evaluate(() => ({ f: window.sightlineViewer.frames, t: performance.now() }));
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  for (let i = 0; i < 40; i++) {
    await page.mouse.move(box.x + box.width / 2 + 8 * i, box.y + box.height / 2 + 2 * i);
    await page.waitForTimeout(50);
  }
  await page.mouse.up();
  const after = await page.evaluate(() => ({ f: window.sightlineViewer.frames, t: performance.now() }));
  const fps = (1000 * (after.f - before.f)) / (after.t - before.t);
  const software = await page.evaluate(() => window.sightlineViewer.softwareGl);
  // Reported, not a speed test: a shared 2-core machine with software WebGL. The floor only
  // catches a page that stopped drawing.
  check(fps >= 0.3, `orbiting a ${triangles}-triangle map: ${fps.toFixed(1)} frames/s (${software ? 'software' : 'GPU'} WebGL)`);
  await page.screenshot({ path: join(artifacts, 'session.png') });
  writeFileSync(join(artifacts, 'viewer-figures.json'), JSON.stringify({ triangles, fps, software, painted }, null, 2));
  check(consoleErrors.length === 0, `no errors in the page console${consoleErrors.length ? ': ' + consoleErrors.join(' | ') : ''}`);

  // 4. An unknown session: a clear error, no crash.
  const other = await context.newPage();
  await other.goto(`${base}/?session=no-such-session`);
  const error = other.locator('#error');
  await error.waitFor({ state: 'visible', timeout: 20000 });
  const text = await error.textContent();
  check(/no session named 'no-such-session'/.test(text), `an unknown session shows an error ("${text}")`);
  await other.screenshot({ path: join(artifacts, 'unknown-session.png') });
} finally {
  await browser.close();
}
console.log(failures ? `${failures} check(s) failed` : 'all browser checks passed');
process.exit(failures ? 1 : 0);
