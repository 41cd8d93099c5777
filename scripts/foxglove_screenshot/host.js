// A minimal host for @foxglove/studio-base's App (what Foxglove Studio's own web package did):
// in-memory settings, one layout (the layout served as layout.json), the MCAP
// data sources, and the deep link of this page (?ds=remote-file&ds.url=...&layoutId=usv).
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
