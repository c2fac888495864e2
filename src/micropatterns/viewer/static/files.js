// micropatterns viewer: "load your own". Noises and a colour map, picked in the slots or
// dropped on the plane, are sent to POST /api/upload, where Python checks and bakes them; a
// bad file gets the server's one-line message and the pattern on screen stays.

import { $, S, busy, error, fetchJSON, message } from "./state.js";
import { loadPattern } from "./upload.js";

function setFile(field, file) {
  if (file) {
    S.files[field] = file;
  } else {
    delete S.files[field];
    // Forget the picker's selection too, or picking the same file again fires no change.
    document.querySelector(`input[data-field="${field}"]`).value = "";
  }
  const slot = document.querySelector(`.slot[data-field="${field}"] .file`);
  slot.textContent = file ? `${file.name} (${(file.size / 1024).toFixed(0)} kB)` : (field === "noise2" ? "optional" : "drop or pick");
}

// Files dropped on the plane: a name that says colour map / palette / cm is the map, else
// the last file; the others are the noises in name order.
function assignDropped(list) {
  const files = [...list].sort((a, b) => a.name.localeCompare(b.name));
  if (files.length < 2 || files.length > 3) {
    error("drop two noises and a colour map, or one noise and a 1D colour map");
    return;
  }
  let i = files.findIndex((f) => /(colou?r.?map|palette|(^|[^a-z])cm)/i.test(f.name));
  if (i < 0) i = files.length - 1;
  const cmap = files.splice(i, 1)[0];
  ["noise1", "noise2", "colormap"].forEach((f) => setFile(f, null));
  files.forEach((f, k) => setFile(`noise${k + 1}`, f));
  setFile("colormap", cmap);
  upload();
}

/** Listen to the slots, the plane's drop and the load / clear buttons. */
export function setupUpload() {
  for (const slot of document.querySelectorAll(".slot")) {
    const field = slot.dataset.field;
    const input = slot.querySelector("input");
    input.addEventListener("change", () => setFile(field, input.files[0] || null));
    slot.addEventListener("dragover", (e) => { e.preventDefault(); slot.classList.add("over"); });
    slot.addEventListener("dragleave", () => slot.classList.remove("over"));
    slot.addEventListener("drop", (e) => {
      e.preventDefault();
      e.stopPropagation();
      slot.classList.remove("over");
      if (e.dataTransfer.files.length) setFile(field, e.dataTransfer.files[0]);
    });
  }
  const stage = $("stage");
  stage.addEventListener("dragover", (e) => { e.preventDefault(); $("drop-hint").hidden = false; });
  stage.addEventListener("dragleave", () => { $("drop-hint").hidden = true; });
  stage.addEventListener("drop", (e) => {
    e.preventDefault();
    $("drop-hint").hidden = true;
    assignDropped(e.dataTransfer.files);
  });
  $("upload").addEventListener("click", () => upload());
  $("clear-files").addEventListener("click", () => ["noise1", "noise2", "colormap"].forEach((f) => setFile(f, null)));
}

async function upload() {
  error("");
  if (!S.files.noise1 || !S.files.colormap) {
    error("pick noise 1 and a colour map (and noise 2 for a 2D colour map)");
    return;
  }
  const total = Object.values(S.files).reduce((n, f) => n + f.size, 0);
  if (total > S.config.max_upload) {
    error(`the files are ${(total / 1048576).toFixed(1)} MB: at most ${S.config.max_upload / 1048576} MB can be uploaded`);
    return;
  }
  const form = new FormData();
  for (const f of S.config.upload_fields) if (S.files[f]) form.append(f, S.files[f], S.files[f].name);
  message("uploading and baking…");
  const names = S.config.upload_fields.filter((f) => S.files[f]).map((f) => S.files[f].name);
  busy(`uploading and baking ${names.join(", ")}…`);
  try {
    const info = await fetchJSON("/api/upload", { method: "POST", body: form });
    await loadPattern(info);
    busy("");
    message(`showing ${info.label}`);
  } catch (e) {
    busy("");
    message("");
    error(String(e.message || e));
  }
}
