// The markup of the pages. The server answers /, /view/{id} (and /upload, /compare when
// upload.html, compare.html are absent) with index.html, so one entry routes by path
// (appMain.js) and puts the page's markup in place before its module runs.

export const listMarkup = `
  <header><h1>Patina</h1><a href="/upload">Upload a scan</a></header>
  <main class="page">
    <h2>Models</h2>
    <p class="error" hidden></p>
    <table class="models"><thead><tr><th></th><th>name</th><th>state</th><th>version</th><th>attributes</th></tr></thead><tbody></tbody></table>
  </main>
`;

// /view/{id} of a private model for a visitor who may not see it (GET /api/models/{id} answered
// 401 "private"): says so and offers to sign in, instead of a viewer that failed.
export const privateMarkup = `
  <header><h1>Patina</h1><a href="/">Models</a></header>
  <main class="page private-model">
    <h2>This model is private</h2>
    <p>Sign in with a viewer token (or better) to see it.</p>
    <p><a class="sign-in" href="/signin.html">Sign in</a></p>
  </main>
`;

// A viewer's chrome (everything but its canvas): the viewer page has one, the compare page two.
export const viewerChrome = `
    <div class="toolbar">
      <a href="/">◀</a><span class="title">Patina</span><span class="version" hidden></span><a class="compare-link" hidden>Compare</a>
      <button class="reset" title="Reset view (R)">Reset</button>
      <label class="display">Show <select class="term" title="Terms (1–4)">
        <option value="0">everything</option>
        <option value="1">occlusion only</option>
        <option value="2">lights only</option>
        <option value="3">colour only</option>
      </select></label>
      <label class="nodata display" hidden><input type="checkbox" checked> no-data tint (N)</label>
      <label class="shpreset display" hidden>Sky <select><option value="overcast">overcast</option><option value="raking">raking light</option></select></label>
      <span class="timelapse" hidden><button class="play" type="button" title="Play / pause the day (Space)">▶</button>
        <select class="speed" title="Time-lapse speed (steps per second)"><option value="1">1/s</option><option value="2">2/s</option><option value="4" selected>4/s</option><option value="8">8/s</option><option value="16">16/s</option></select>
        <label title="Start the day again after its last step"><input class="loop" type="checkbox" checked> loop</label></span>
      <label class="timeofday" hidden title="Time of day, the site's local time (sun and sky of the baked steps; ← → or [ ] step)">Time <span class="sunstart"></span><input class="sunstep" type="range" min="0" max="0" step="1" value="0"><span class="sunend"></span> <span class="suntime"></span></label>
      <label class="display"><span class="exposure-label">Exposure</span> <input class="exposure" type="range" min="0.2" max="3" step="0.05" value="1"></label>
      <label class="display autoexposure" hidden title="Exposure follows the day's light (from the step's sky and sun); EV adds to it"><input type="checkbox" checked> auto</label>
      <label class="display" title="Tone mapping of the shading and the sky">Tone <select class="tonecurve"><option value="none">none</option><option value="reinhard">Reinhard</option><option value="aces">ACES filmic</option></select></label>
      <label class="display ground" hidden title="The ground below the sky's horizon"><input type="checkbox" checked> ground</label>
      <label class="display">Gamma <input class="gamma" type="range" min="1" max="3" step="0.05" value="2.2"></label>
      <label class="tools">Error px <input class="error" type="number" min="0.25" max="20" step="0.25" style="width:4rem"></label>
      <button class="place tools" hidden title="Click the surface to place a hot spot">Place hot spot</button>
      <button class="save-view" hidden title="Store this view as the layout's initial camera (staff)">Use current view</button>
    </div>
    <div class="stats"></div>
    <canvas class="light" width="90" height="90" title="Light direction"></canvas>
    <div class="status"></div>
    <div class="errors" hidden></div>
    <div class="hotspot-panel" hidden></div>
    <nav class="hotspot-list" hidden></nav>
    <div class="caption" hidden><span class="caption-title"></span> <span class="caption-credit"></span></div>
`;

export const viewerMarkup = `
  <div class="viewer">
    <canvas class="main"></canvas>${viewerChrome}
  </div>
`;

// /compare?left=ID[@v]&right=ID[@v]: one canvas, an input area per side, a viewer's chrome per side.
export const compareMarkup = `
  <div class="compare side-by-side">
    <canvas class="main"></canvas>
    <div class="compare-input" data-side="left"></div>
    <div class="compare-input" data-side="right"></div>
    <div class="swipe-line" hidden title="Drag to move the split"></div>
    <div class="compare-errors" hidden></div>
    <div class="viewer side" data-side="left"><div class="side-label"></div>${viewerChrome}</div>
    <div class="viewer side" data-side="right"><div class="side-label"></div>${viewerChrome}</div>
    <div class="compare-bar">
      <a href="/">◀</a>
      <label title="Side by side or one canvas split by a slider">Mode <select class="compare-mode">
        <option value="sideBySide">side by side</option>
        <option value="swipe">swipe</option>
      </select></label>
      <label class="swipe-control" hidden>Split <input class="swipe" type="range" min="0" max="1" step="0.001" value="0.5"></label>
      <span>Linked:</span>
      <label><input type="checkbox" class="link" data-link="camera" checked> camera</label>
      <label><input type="checkbox" class="link" data-link="light" checked> light</label>
      <label><input type="checkbox" class="link" data-link="section" checked> section</label>
      <label><input type="checkbox" class="link" data-link="time" checked> time</label>
      <label><input type="checkbox" class="link" data-link="display" checked> display</label>
    </div>
  </div>
`;

export const staffMarkup = `
  <header><h1>Patina</h1><a href="/">Models</a><a class="viewer-link" href="#">Viewer</a><a class="session-link" href="/signin.html">Sign-in</a></header>
  <main class="page staff">
    <h2 class="model-name">Model</h2>
    <p class="signed-in"></p>
    <p class="error" hidden></p>
    <section class="manage-area">
      <h3>Model</h3>
      <p><label>Name <input class="manage-name" size="40" maxlength="200"></label> <button class="manage-rename" type="button">Rename</button></p>
      <p><label>Visibility <select class="manage-visibility">
        <option value="public">public: anyone can view it</option>
        <option value="private">private: a viewer token is needed</option>
      </select></label> <button class="manage-visibility-save" type="button">Save visibility</button></p>
      <p><button class="manage-delete danger" type="button">Delete model…</button></p>
      <p class="manage-state"></p>
      <p class="manage-error error" hidden></p>
    </section>
    <section class="versions-area">
      <h3>Versions</h3>
      <table class="versions"><thead><tr><th>version</th><th>baked</th><th>scene</th><th>stats</th><th></th></tr></thead><tbody></tbody></table>
    </section>
    <section class="layout-area">
      <h3>Layout</h3>
      <p class="layout-state"></p>
      <textarea class="layout-json" spellcheck="false"></textarea>
      <p><button class="layout-save" type="button">Save layout</button> <button class="layout-reload" type="button">Reload</button></p>
      <p class="layout-error error" hidden></p>
    </section>
    <section class="hotspots-area">
      <h3>Hot spots</h3>
      <table class="listing hotspots"><thead><tr><th>title</th><th>kind</th><th>target</th><th>image</th><th></th></tr></thead><tbody></tbody></table>
      <p class="hotspot-error error" hidden></p>
    </section>
  </main>
`;

export const uploadMarkup = `
  <header><h1>Patina</h1><a href="/">Models</a><a class="session-link" href="/signin.html">Sign-in</a></header>
  <main class="page upload">
    <h2>Upload a scan</h2>
    <p class="signed-in"></p>
    <form>
      <fieldset>
        <legend>Model</legend>
        <label>Name <input name="name" required size="32"></label>
        <label>Scene preset
          <select name="kind">
            <option value="object">object (colour + ambient occlusion, head-light)</option>
            <option value="site">site (sun + sky + SH occlusion)</option>
            <option value="print">print (ambient occlusion only)</option>
          </select>
        </label>
        <div class="effects">
          <label><input type="checkbox" name="color"> colour (from the photos, else the scan's own)</label>
          <span class="color-hint" hidden>colour needs photos with their cameras, or a scan with vertex colours or a texture (a ZIP of the scan with its texture)</span>
          <span class="photos masks">weight masks
            <label><input type="checkbox" name="maskAngle" checked> angle</label>
            <label><input type="checkbox" name="maskDepth" checked> depth</label>
            <label><input type="checkbox" name="maskBorder" checked> border</label>
            <label><input type="checkbox" name="maskStencil"> stencil</label>
            <label><input type="checkbox" name="maskFocus"> focus</label>
          </span>
          <label><input type="checkbox" name="ambientOcclusion"> ambient occlusion, rays <input name="aoRays" type="number" min="1" max="4096" value="128" style="width:5rem"></label>
          <label><input type="checkbox" name="shOcclusion"> SH occlusion, order <select name="shOrder"><option>1</option><option>2</option></select></label>
          <label><input type="checkbox" name="sun"> sun shadows</label>
          <label><input type="checkbox" name="sky"> sky</label>
        </div>
      </fieldset>
      <fieldset class="site" hidden>
        <legend>Site (the day the sun shadows are baked for)</legend>
        <div class="site-fields">
          <label>Latitude ° <input name="latitude" inputmode="decimal" size="10" placeholder="37.9715"></label>
          <span class="field-error" data-field="latitude" hidden></span>
          <label>Longitude ° (east +) <input name="longitude" inputmode="decimal" size="10" placeholder="23.7267"></label>
          <span class="field-error" data-field="longitude" hidden></span>
          <label>Date <input name="date" size="10" placeholder="YYYY-MM-DD"></label>
          <span class="field-error" data-field="date" hidden></span>
          <label>Time zone (UTC offset in force that day) <input name="timeZone" size="6" placeholder="+03:00"></label>
          <span class="field-error" data-field="timeZone" hidden></span>
          <label>North azimuth ° (true north clockwise from the model's +y) <input name="northAzimuthDeg" inputmode="decimal" size="6" value="0"></label>
          <span class="field-error" data-field="northAzimuthDeg" hidden></span>
          <label>Steps <input name="steps" inputmode="numeric" size="5" value="92"></label>
          <span class="field-error" data-field="steps" hidden></span>
          <label>From <input name="startTime" size="5" placeholder="sunrise"></label>
          <span class="field-error" data-field="startTime" hidden></span>
          <label>to <input name="endTime" size="5" placeholder="sunset"></label>
          <span class="field-error" data-field="endTime" hidden></span>
        </div>
        <figure class="sun-plot">
          <svg class="sun-path" viewBox="-118 -118 236 236" width="236" height="236" role="img" aria-label="the sun's path over the day">
            <circle class="altitude" r="66.67"></circle><circle class="altitude" r="33.33"></circle>
            <circle class="horizon" r="100"></circle>
            <text x="0" y="-104">N</text><text x="108" y="4">E</text><text x="0" y="113">S</text><text x="-108" y="4">W</text>
            <line class="model-y" x1="0" y1="0" x2="0" y2="-100"></line><text class="model-y-label" x="6" y="-60">+y</text>
            <path class="path"></path><g class="hours"></g><g class="steps"></g>
          </svg>
          <figcaption class="sun-summary">enter the site's latitude and longitude</figcaption>
        </figure>
      </fieldset>
      <fieldset>
        <legend>Files</legend>
        <label>Mesh (PLY / OBJ / STL / glTF / GLB, or a ZIP of the scan with its textures and buffers) <input name="mesh" type="file" accept=".ply,.obj,.stl,.gltf,.glb,.zip" required></label>
        <label>Photos <input name="photos" type="file" multiple accept="image/*,.exr,.tif,.tiff"></label>
        <label>Cameras (Patina JSON, COLMAP cameras.txt + images.txt, or Bundler bundle.out + list.txt) <input name="cameras" type="file" multiple accept=".json,.txt,.out"></label>
      </fieldset>
      <p class="resume" hidden></p>
      <button type="submit">Upload and bake</button>
    </form>
    <section class="progress-area" hidden>
      <h3>Progress</h3>
      <div class="progress upload-bar"><span>mesh upload</span><progress max="1" value="0"></progress><span class="pct">0%</span></div>
      <div class="stages"></div>
      <p class="state"></p>
      <p class="error" hidden></p>
      <p class="done" hidden><a class="view-link" href="#">Open the viewer</a></p>
    </section>
    <section class="color-report" hidden>
      <h3>Photos</h3>
      <p class="color-summary"></p>
      <table class="photos-table">
        <thead><tr><th>photo</th><th>weight</th><th>mean / min / max weight</th><th>vertices</th><th>coherence ΔE</th><th>flagged</th><th>proposed correction</th><th></th></tr></thead>
        <tbody></tbody>
      </table>
      <p class="color-error error" hidden></p>
    </section>
  </main>
`;

// The sign-in page (/signin.html): a token for the session cookie; who is signed in; sign out.
export const signInMarkup = `
  <header><h1>Patina</h1><a href="/">Models</a><a href="/upload">Upload a scan</a><a class="tokens-link" href="/tokens.html" hidden>Tokens</a></header>
  <main class="page signin">
    <h2>Sign in</h2>
    <p class="why" hidden></p>
    <section class="who" hidden>
      <p class="who-line"></p>
      <p><button class="sign-out" type="button">Sign out</button> <a class="next-link" hidden>Back to the page you were on</a></p>
    </section>
    <form class="signin-form">
      <label>Token <input name="token" type="password" autocomplete="off" size="56" required placeholder="pt_… (from an admin or patina-server token create)"></label>
      <button type="submit">Sign in</button>
    </form>
    <p class="error" hidden></p>
  </main>
`;

// The admins' token page (/tokens.html): create (the secret shown once), list, revoke.
export const tokensMarkup = `
  <header><h1>Patina</h1><a href="/">Models</a><a class="session-link" href="/signin.html">Sign-in</a></header>
  <main class="page tokens">
    <h2>Tokens</h2>
    <p class="signed-in"></p>
    <form class="create-token">
      <fieldset>
        <legend>New token</legend>
        <label>Label <input name="label" required maxlength="200" size="32" placeholder="Reading room"></label>
        <label>Role <select name="role"><option value="viewer">viewer</option><option value="staff" selected>staff</option><option value="admin">admin</option></select></label>
        <label>Expires <input name="expires" type="datetime-local"> <small>(empty: never)</small></label>
        <button type="submit">Create</button>
      </fieldset>
    </form>
    <section class="new-secret" hidden>
      <p>The new token, shown this once (only its hash is kept): copy it now.</p>
      <p><input class="secret" readonly size="60"> <button class="copy-secret" type="button">Copy</button> <span class="copied" hidden>copied</span></p>
    </section>
    <p class="error" hidden></p>
    <table class="listing token-list"><thead><tr><th>id</th><th>label</th><th>role</th><th>created</th><th>last used</th><th>expires</th><th>state</th><th></th></tr></thead><tbody></tbody></table>
  </main>
`;
