//! Files handed to the browser as downloads (where the desktop app writes a file).

#[cfg(target_arch = "wasm32")]
use wasm_bindgen::JsCast as _;

#[cfg(target_arch = "wasm32")]
/// Hands `bytes` to the browser as a download named `name` (where the desktop app writes a file).
pub fn download(name: &str, bytes: &[u8]) -> Result<(), String> {
    let js = |e: wasm_bindgen::JsValue| e.as_string().unwrap_or_else(|| format!("{e:?}"));
    let document = web_sys::window().and_then(|w| w.document()).ok_or("no document")?;
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let blob = web_sys::Blob::new_with_u8_array_sequence(&parts).map_err(js)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob).map_err(js)?;
    let link: web_sys::HtmlAnchorElement = document.create_element("a").map_err(js)?.dyn_into().map_err(|_| "no <a> element")?;
    link.set_href(&url);
    link.set_download(name);
    link.click();
    web_sys::Url::revoke_object_url(&url).map_err(js)
}

/// Natively there is no browser: the desktop app writes files itself.
#[cfg(not(target_arch = "wasm32"))]
pub fn download(name: &str, _bytes: &[u8]) -> Result<(), String> {
    Err(format!("{name}: downloads are the browser's; the desktop app writes files"))
}
