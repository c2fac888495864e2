// micropatterns viewer: the preset gallery (a thumbnail button per preset, the current one
// marked) and the histograms under the noise pictures of the inputs panel.

import { afterFrame } from "./loop.js";
import { $, S, el } from "./state.js";
import { choosePreset } from "./ui.js";

/** A button per preset of the config. */
export function setupGallery() {
  const box = $("gallery");
  for (const p of S.config.presets) {
    const b = el("button", { type: "button", title: p.description, role: "listitem" },
                 el("img", { src: p.thumbnail, alt: p.name, loading: "lazy" }), el("span", { textContent: p.name }));
    b.dataset.preset = p.name;
    b.addEventListener("click", () => choosePreset(p.name));
    box.append(b);
  }
}

// Each noise picture of the inputs panel gets its histogram (its grey levels, 32 bins).
function histograms() {
  for (const fig of document.querySelectorAll("#inputs figure")) {
    const img = fig.querySelector("img");
    if (!/^noise/.test(img.alt)) continue;
    const cv = el("canvas", { className: "hist", width: 84, height: 28 });
    cv.title = `histogram of ${img.alt}`;
    fig.insertBefore(cv, fig.querySelector("figcaption"));
    const draw = () => {
      const n = Math.min(256, img.naturalWidth), m = Math.min(256, img.naturalHeight);
      const off = el("canvas", { width: n, height: m }).getContext("2d");
      off.drawImage(img, 0, 0, n, m);
      const px = off.getImageData(0, 0, n, m).data;
      const bins = new Array(32).fill(0);
      for (let i = 0; i < px.length; i += 4) bins[Math.min(31, ((0.2126 * px[i] + 0.7152 * px[i + 1] + 0.0722 * px[i + 2]) / 256 * 32) | 0)]++;
      const top = Math.max(...bins), g = cv.getContext("2d");
      g.fillStyle = "#8cf";
      bins.forEach((v, i) => { const h = v / top * cv.height; g.fillRect(i * cv.width / 32, cv.height - h, cv.width / 32 - 0.5, h); });
      cv.dataset.bins = bins.join(",");
    };
    if (img.complete && img.naturalWidth) draw(); else img.addEventListener("load", draw, { once: true });
  }
}

/**
 * Mark the pattern's preset in the gallery and give its noise pictures their histograms.
 * @param {object} info - the page_pattern JSON
 */
export function galleryShown(info) {
  const preset = (info.label.match(/^(\S+) \(preset/) || [])[1];
  for (const b of document.querySelectorAll("#gallery button")) b.classList.toggle("current", b.dataset.preset === preset);
  afterFrame(histograms);     // after ui.js's showInputs (also after the frame, asked for first)
}
