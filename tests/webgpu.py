"""WGSL validated by Chromium's own WebGPU (Tint, Dawn's compiler, on SwiftShader).

Tint is what compiles a bake's WGSL in a real browser, so it is the validator the tests use:
no separate ``tint`` binary (it is no Debian package, crate or npm package). Each source becomes
``device.createShaderModule``; ``getCompilationInfo()`` gives Tint's messages and a
``validation`` error scope catches what it reports only through the device.
"""

from __future__ import annotations

import pytest

from micropatterns.bench.browser import WEBGPU_FLAGS, chromium_path

PAGE = """<!doctype html><meta charset="utf-8"><title>WGSL validation</title>
<script type="module">
window.validate = async (sources) => {
  if (!navigator.gpu) return { error: "navigator.gpu is missing: WebGPU is off" };
  const adapter = await navigator.gpu.requestAdapter();
  if (!adapter) return { error: "no WebGPU adapter (SwiftShader)" };
  const device = await adapter.requestDevice();
  const out = {};
  for (const [name, code] of Object.entries(sources)) {
    device.pushErrorScope("validation");
    const module = device.createShaderModule({ code });
    const info = await module.getCompilationInfo();
    const scope = await device.popErrorScope();
    out[name] = info.messages.filter((m) => m.type === "error")
      .map((m) => `${m.lineNum}:${m.linePos}: ${m.message}`);
    if (scope && !out[name].length) out[name].push(scope.message);
  }
  device.destroy();
  return { ok: out };
};
document.title = "ready";
</script>
"""


def wgsl_errors(playwright, serve, tmp_path, sources: dict[str, str]) -> dict[str, list[str]]:
    """``{name: [Tint's error lines]}`` for each WGSL source (an empty list: valid); ``serve``
    is the conftest fixture (WebGPU needs a secure context: a page from 127.0.0.1)."""
    (tmp_path / "validate.html").write_text(PAGE, encoding="utf-8")
    url = serve(tmp_path)
    chrome = playwright.chromium.launch(executable_path=chromium_path(), args=WEBGPU_FLAGS, headless=True)
    try:
        page = chrome.new_page()
        page.goto(f"{url}/validate.html")
        page.wait_for_function("document.title === 'ready'", timeout=60_000)
        res = page.evaluate("(s) => validate(s)", sources)
    finally:
        chrome.close()
    if "error" in res:
        pytest.fail(f"Chromium's WebGPU cannot validate WGSL here: {res['error']}")
    return res["ok"]


def assert_valid_wgsl(playwright, serve, tmp_path, sources: dict[str, str]) -> None:
    """Every source compiles in Chromium's WebGPU, or the test fails with Tint's messages."""
    bad = {name: errs for name, errs in wgsl_errors(playwright, serve, tmp_path, sources).items() if errs}
    assert not bad, "Tint (Chromium's WebGPU) rejects:\n" + "\n".join(
        f"{name}: {line}" for name, errs in bad.items() for line in errs[:10])
