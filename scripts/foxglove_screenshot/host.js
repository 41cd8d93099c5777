// A minimal host for @foxglove/studio-base's App (what Foxglove Studio's own web package did):
// in-memory settings, one layout (the layout served as layout.json), the MCAP
// data sources, and the deep link of this page (?ds=remote-file&ds.url=...&layoutId=usv, or
// ?ds=foxglove-websocket&ds.url=ws://...&layoutId=usv for a live bridge).
// Studio 1.48's WebSocket client offers only the protocol's old subprotocol name,
// foxglove.websocket.v1; foxglove-sdk's server (the live bridge) accepts only the new one,
// foxglove.sdk.v1. The messages are the same: the socket's worker is asked for the new name and
// the client told the old one, so this Studio can open the live bridge.
(() => {
  const OLD = "foxglove.websocket.v1", NEW = "foxglove.sdk.v1";
  const NativeWorker = self.Worker;
  self.Worker = class extends NativeWorker {
    postMessage(msg, ...rest) {
      if (msg?.type === "open" && Array.isArray(msg.data?.protocols)) {
        msg = { ...msg, data: { ...msg.data, protocols: msg.data.protocols.map((p) => (p === OLD ? NEW : p)) } };
      }
      return super.postMessage(msg, ...rest);
    }
    set onmessage(fn) {
      super.onmessage = fn && ((ev) => (ev.data?.type === "open" && ev.data.protocol === NEW
        ? fn({ data: { ...ev.data, protocol: OLD } }) : fn(ev)));
    }
    get onmessage() { return super.onmessage; }
  };
})();
(async () => {
  const layoutData = await (await fetch("layout.json")).json();
  const settings = new Map([["colorScheme", "dark"], ["timezone", "UTC"], ["telemetry.telemetryEnabled", false],
    ["telemetry.crashReportingEnabled", false], ["onboarding.welcomeTour", false]]);
  const listeners = new Map();
  const appConfiguration = {
    get: (k) => settings.get(k),
    set: async (k, v) => { settings.set(k, v); (listeners.get(k) ?? []).forEach((cb) => cb(v)); },
    addChangeListener: (k, cb) => listeners.set(k, [...(listeners.get(k) ?? []), cb]),
    removeChangeListener: (k, cb) => listeners.set(k, (listeners.get(k) ?? []).filter((x) => x !== cb)),
  };
  const layouts = new Map([["usv", { id: "usv", name: "usv", permission: "CREATOR_WRITE",
    baseline: { data: layoutData, savedAt: new Date().toISOString() }, working: undefined, syncInfo: undefined }]]);
  const layoutStorage = {
    list: async () => [...layouts.values()],
    get: async (_ns, id) => layouts.get(id),
    put: async (_ns, layout) => { layouts.set(layout.id, layout); return layout; },
    delete: async (_ns, id) => { layouts.delete(id); },
    migrateUnnamespacedLayouts: async () => {},
    importLayouts: async () => {},
  };
  const dataSources = [new self.RemoteDataSourceFactory(), new self.McapLocalDataSourceFactory(),
    new self.FoxgloveWebSocketDataSourceFactory()];
  await self.initI18n();
  ReactDOM.render(React.createElement(self.App, {
    deepLinks: [window.location.href], appConfiguration, dataSources, layoutStorage, extensionLoaders: [],
    enableGlobalCss: true, enableLaunchPreferenceScreen: false,
  }), document.getElementById("root"));
})().catch((e) => { document.body.innerText = "host error: " + e; console.error(e); });
