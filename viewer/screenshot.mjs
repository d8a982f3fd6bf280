// Screenshot of a replay page for the README: node screenshot.mjs page.html out.png [t] [width] [height]
// (headless Chromium at /usr/bin/chromium or $CHROMIUM, as the browser test runs it).
import { chromium } from 'playwright-core';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const [html, out, t = '6', width = '960', height = '540'] = process.argv.slice(2);
if (!html || !out) {
  console.error('usage: node screenshot.mjs page.html out.png [t] [width] [height]');
  process.exit(2);
}
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--enable-unsafe-swiftshader', '--use-angle=swiftshader', '--disable-quic',
    '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
try {
  const page = await browser.newPage({ viewport: { width: +width, height: +height }, deviceScaleFactor: 1 });
  await page.goto(pathToFileURL(resolve(html)).href);
  await page.waitForFunction(() => window.spherebotView && window.spherebotView.ready);
  await page.evaluate((tt) => { window.spherebotView.pause(); window.spherebotView.seek(tt); }, +t);
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  await page.screenshot({ path: out });
} finally {
  await browser.close();
}
