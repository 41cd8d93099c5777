// Open the host page in headless Chromium (Debian's /usr/bin/chromium, software WebGL) and save a
// screenshot once Foxglove Studio has had `wait` seconds to load the bag and draw.
//   node shot.mjs URL OUT.png [wait_s]
import { chromium } from "playwright-core";

const [url, out, waitS = "60"] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
    "--disable-quic"],
});
const page = await browser.newPage({ viewport: { width: 1600, height: 1000 } });
page.on("pageerror", (e) => console.log("pageerror:", String(e).slice(0, 300)));
await page.goto(url, { timeout: 180000 });
await page.waitForTimeout(Number(waitS) * 1000);
await page.mouse.click(24, 24); // fold the data-source sidebar the app opens with a bag
// and close the 3D panel's first-use hint ("Open settings to configure topics and layers.")
const hint = page.locator('[role="tooltip"] button');
if (await hint.count()) await hint.first().click({ timeout: 5000 }).catch(() => {});
await page.waitForTimeout(3000);
await page.screenshot({ path: out });
await browser.close();
