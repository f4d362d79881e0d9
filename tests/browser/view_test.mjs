// handeye-view in a real browser: Debian's chromium, headless, driven by
// puppeteer-core. Run by tests/tools/view_test.py with a daemon and a viewer
// it started:
//   node view_test.mjs URL HANDEYE DOMAIN SCREENSHOT
// Checks: the page loads and the image is not blank; the joint values follow
// the daemon's; a click on the ball makes the head look at it, and the image
// changes as the head moves; clicking E-STOP makes the daemon's latched
// status show it (the time is printed), and release ends it. Saves a
// screenshot. Prints one JSON line of what it measured; exits 1 on a failed
// check, saying which.
import { execFileSync } from "node:child_process";
import puppeteer from "puppeteer-core";

const [url, handeye, domain, screenshot] = process.argv.slice(2);
const fail = (why) => {
  console.error(`view_test: ${why}`);
  process.exit(1);
};
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const cli = (...args) =>
  JSON.parse(execFileSync(handeye, ["--domain", domain, "--timeout", "3", "--json", ...args], { encoding: "utf8" })
    .trim().split("\n").pop());

// The daemon's joints, by name, from the command-line client.
function daemonJoints() {
  const names = cli("status").joints.map((j) => j.name);
  const out = execFileSync(handeye, ["--domain", domain, "--json", "watch", "--seconds", "0.3"], { encoding: "utf8" });
  const last = JSON.parse(out.trim().split("\n").pop());
  const j = {};
  names.forEach((n, i) => (j[n] = last.position[i]));
  return j;
}

const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
});
const measured = {};
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 900 });
  await page.goto(url, { waitUntil: "load" });
  await page.waitForFunction(() => {
    const img = document.getElementById("camera");
    return img.complete && img.naturalWidth > 0;
  }, { timeout: 15000 });

  // The image as the page has it: its luminance's spread, and a digest.
  const look = () => page.evaluate(() => {
    const img = document.getElementById("camera");
    const c = document.createElement("canvas");
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const g = c.getContext("2d");
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let n = 0, s = 0, s2 = 0, digest = 0;
    for (let i = 0; i < d.length; i += 4 * 7) {
      const y = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
      n += 1;
      s += y;
      s2 += y * y;
      digest = (digest * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) % 1000000007;
    }
    return { width: c.width, height: c.height, std: Math.sqrt(s2 / n - (s / n) ** 2), digest, src: img.src };
  });
  const first = await look();
  measured.image = { width: first.width, height: first.height, std: first.std };
  if (first.width !== 1024 || first.height !== 768) fail(`the image is ${first.width} x ${first.height}`);
  if (!(first.std > 10)) fail(`the image is blank (luminance spread ${first.std})`);

  // The joint table follows the daemon's joints.
  const pageJoints = () => page.evaluate(() => {
    const j = {};
    for (const row of document.querySelectorAll("#joints tbody tr"))
      j[row.dataset.joint] = Number(row.querySelector(".measured").textContent);
    return j;
  });
  await page.waitForFunction(() => document.querySelectorAll("#joints tbody tr").length > 0, { timeout: 5000 });
  // The page's reading lies between the daemon's just before and just
  // after it, give or take the encoder's noise: at rest a reading is off
  // by one unit (0.35 deg, 0.0061 rad) either way about one time in ten,
  // so two readings can be two units (0.0122 rad) apart.
  const compareJoints = async (when) => {
    const earlier = daemonJoints();
    await sleep(600);  // the page's next state
    const ours = await pageJoints();
    const later = daemonJoints();
    for (const [name, v] of Object.entries(earlier)) {
      if (!(name in ours)) fail(`${when}: the page has no joint ${name}`);
      const lo = Math.min(v, later[name]) - 0.015, hi = Math.max(v, later[name]) + 0.015;
      if (!(ours[name] >= lo && ours[name] <= hi))
        fail(`${when}: ${name} is ${ours[name]} on the page, ${v} then ${later[name]} in the daemon`);
    }
    return later;
  };
  const before = await compareJoints("at rest");
  // The behaviours' table has the daemon's (here the gaze alone).
  await page.waitForSelector('#behaviours tr[data-behaviour="gaze"]', { timeout: 5000 });
  measured.behaviours = await page.$$eval("#behaviours tbody tr", (rows) => rows.map((r) => r.dataset.behaviour));

  // A click on the ball (the largest percept, off the centre): the head
  // looks at it, and it comes into the central area.
  const state = await (await fetch(new URL("state.json", url))).json();
  const ball = state.percepts && state.percepts.items[0];
  if (!ball) fail("the eye sees no ball to click on");
  if (ball.area === "central") fail("the ball is in the central area already");
  const box = await (await page.$("#camera")).boundingBox();
  await page.mouse.click(box.x + (ball.u * box.width) / 1024, box.y + (ball.v * box.height) / 768);
  await page.waitForFunction(() => (document.getElementById("answer").dataset.outcome || "") !== "", { timeout: 15000 });
  const answer = await page.$eval("#answer", (e) => e.textContent);
  // Done, or at the head's limit towards the point on the ball's ray
  // (its depth unknown outside the central area): the ball must then be in
  // the central area all the same.
  measured.look = answer.split("\n")[0];
  if (!answer.startsWith("look: done") && !answer.includes("beyond the head's pan/tilt range"))
    fail(`the click's look: ${answer}`);
  let fixated = false;
  for (let i = 0; i < 30 && !fixated; ++i) {
    const s = await (await fetch(new URL("state.json", url))).json();
    fixated = s.percepts && s.percepts.fixated === 0;
    if (!fixated) await sleep(100);
  }
  if (!fixated) fail("after the look the ball is not in the central area");
  const after = await compareJoints("after the look");
  measured.head_moved = { pan: after.pan - before.pan, tilt: after.tilt - before.tilt };
  if (Math.hypot(after.pan - before.pan, after.tilt - before.tilt) < 0.02) fail("the head did not move");
  await sleep(800);  // the page's image of the new view
  const moved = await look();
  if (moved.digest === first.digest) fail("the image did not change as the head moved");

  // E-stop from the page, seen in the daemon's latched status.
  const t0 = Date.now();
  await page.click("#estop");
  let estopped = false;
  while (!estopped && Date.now() - t0 < 5000) estopped = cli("status").estopped === true;
  measured.estop_to_status_ms = Date.now() - t0;
  if (!estopped) fail("the daemon's status does not show the e-stop");
  await page.waitForFunction(() => document.getElementById("daemon").dataset.estopped === "true", { timeout: 3000 });
  await page.screenshot({ path: screenshot });
  await page.click("#release");
  let released = false;
  for (let i = 0; i < 30 && !released; ++i) {
    released = cli("status").estopped === false;
    if (!released) await sleep(100);
  }
  if (!released) fail("release did not end the e-stop");
  console.log(JSON.stringify(measured));
} finally {
  await browser.close();
}
