// Start Foxglove Studio (the globals exported by assets/index.js) the way its web package does.
// Layout storage and app settings live in memory; the kin_ros layout is seeded from
// /layout.json and selected through the user profile ('studio.profile-data' in localStorage,
// which is cleared first: each load is a first visit).
'use strict';

const LAYOUT_ID = 'kin_ros';
const LAYOUT_NAME = 'kin_ros';

class MemoryAppConfiguration {
  constructor(defaults) {
    this.values = new Map(Object.entries(defaults));
    this.listeners = new Map();
  }
  get(key) { return this.values.get(key); }
  async set(key, value) {
    this.values.set(key, value);
    for (const cb of this.listeners.get(key) ?? []) { cb(value); }
  }
  addChangeListener(key, cb) {
    if (!this.listeners.has(key)) { this.listeners.set(key, new Set()); }
    this.listeners.get(key).add(cb);
  }
  removeChangeListener(key, cb) { this.listeners.get(key)?.delete(cb); }
}

class MemoryLayoutStorage {
  constructor() { this.namespaces = new Map(); }
  space(namespace) {
    if (!this.namespaces.has(namespace)) { this.namespaces.set(namespace, new Map()); }
    return this.namespaces.get(namespace);
  }
  async list(namespace) { return Array.from(this.space(namespace).values()); }
  async get(namespace, id) { return this.space(namespace).get(id); }
  async put(namespace, layout) { this.space(namespace).set(layout.id, layout); return layout; }
  async delete(namespace, id) { this.space(namespace).delete(id); }
  async importLayouts({ fromNamespace, toNamespace }) {
    for (const layout of await this.list(fromNamespace)) {
      await this.put(toNamespace, layout);
      await this.delete(fromNamespace, layout.id);
    }
  }
}

// Studio opens local files with window.showOpenFilePicker; headless Chromium under playwright
// has no picker for it, so an <input type=file> stands in (playwright answers its file chooser).
window.showOpenFilePicker = () => new Promise((resolve) => {
  const input = document.createElement('input');
  input.type = 'file';
  input.style.display = 'none';
  input.addEventListener('change', () => {
    const handles = Array.from(input.files).map((file) => ({
      kind: 'file',
      name: file.name,
      getFile: async () => file,
      queryPermission: async () => 'granted',
      requestPermission: async () => 'granted',
    }));
    input.remove();
    resolve(handles);
  });
  input.addEventListener('cancel', () => { input.remove(); resolve([]); });
  document.body.appendChild(input);
  input.click();
});

async function main() {
  // ?layout=/files/NAME seeds another layout (StudioServer's files) instead of /layout.json.
  const source = new URLSearchParams(window.location.search).get('layout') ?? '/layout.json';
  const layout = await (await fetch(source)).json();
  const now = new Date().toISOString();
  const storage = new MemoryLayoutStorage();
  await storage.put('local', {
    id: LAYOUT_ID, name: LAYOUT_NAME, permission: 'CREATOR_WRITE',
    baseline: { data: layout, savedAt: now }, working: undefined, syncInfo: undefined,
  });
  // Every load starts as a first visit with the kin_ros layout selected.
  localStorage.clear();
  localStorage.setItem('studio.profile-data', JSON.stringify({ currentLayoutId: LAYOUT_ID }));

  await self.initI18n();
  const dataSources = [
    new self.FoxgloveWebSocketDataSourceFactory(),
    new self.McapLocalDataSourceFactory(),
  ];
  const app = React.createElement(self.App, {
    deepLinks: [window.location.href],
    dataSources,
    appConfiguration: new MemoryAppConfiguration({}),
    layoutStorage: storage,
    extensionLoaders: [],
    enableLaunchPreferenceScreen: false,
    enableGlobalCss: true,
  });
  ReactDOM.render(app, document.getElementById('root'));
}

main().catch((error) => { console.error('kin_ros host page: ' + (error.stack || error)); });
