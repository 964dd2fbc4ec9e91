// Offline support: the page's own files (HTML, JS, CSS, the wasm package, the reference bodies)
// are fetched from the network first and kept in a cache; when the network is gone, the cached copy
// is served, so a page once loaded opens again offline. Nothing but the page's own origin is touched.
const CACHE = 'repose-viewer-v1';

self.addEventListener('install', () => self.skipWaiting());
self.addEventListener('activate', (event) => event.waitUntil(self.clients.claim()));

self.addEventListener('fetch', (event) => {
  const req = event.request;
  if (req.method !== 'GET' || new URL(req.url).origin !== self.location.origin) return;
  event.respondWith(
    fetch(req)
      .then((res) => {
        if (res.ok && res.type === 'basic') {
          const copy = res.clone();
          event.waitUntil(caches.open(CACHE).then((c) => c.put(req, copy)).catch(() => {}));
        }
        return res;
      })
      .catch(async () => {
        const hit = await caches.match(req, { ignoreSearch: req.mode === 'navigate' });
        if (hit) return hit;
        throw new Error(`offline and not cached: ${req.url}`);
      }),
  );
});
