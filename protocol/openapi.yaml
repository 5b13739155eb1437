openapi: 3.0.3
info:
  title: Patina HTTP API
  version: "1"
  description: |
    DESIGN.md "HTTP API v1" as patina-server implements it (server/README.md).
    Errors are JSON `{"error": {"code", "message"}}` with the HTTP status of their class
    (400 invalid_argument, 401 unauthorized, 403 forbidden, 404 not_found, 409 conflict,
    412/428 preconditions, 413 too large, 415 content type, 416 range, 431 header too large,
    503 too many connections). Tokens are `Authorization: Bearer <token>`; roles
    viewer < staff < admin. "viewer*" routes are open for public models and need a viewer
    token for private ones. JSON responses are gzip-compressed when the client accepts it.
    tests/unit/server/openapi_test.cpp checks that every route below is registered and vice versa.
servers:
  - url: http://127.0.0.1:8080
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  schemas:
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code: {type: string, example: invalid_argument}
            message: {type: string}
    Model:
      type: object
      properties:
        id: {type: integer}
        name: {type: string}
        public: {type: boolean}
        state: {type: string, enum: [empty, queued, running, ready, failed]}
        version: {type: integer, nullable: true}
        job: {type: integer, nullable: true, description: the latest job}
        scene: {type: object, description: the canonical scene (DESIGN.md "Scene")}
        attributes: {type: array, items: {type: object}}
        stats: {type: object, properties: {nodes: {type: integer}, bytes: {type: integer}, triangles: {type: integer}}}
        index: {type: string, nullable: true, description: URL of the current version's index}
    Job:
      type: object
      properties:
        id: {type: integer}
        model: {type: integer}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        stage: {type: string}
        progress: {type: number, minimum: 0, maximum: 1}
        error: {type: string, nullable: true}
        attempts: {type: integer}
        maxAttempts: {type: integer}
        stages:
          type: array
          items:
            type: object
            properties:
              name: {type: string}
              seconds: {type: number}
              fraction: {type: number}
              metrics: {type: object}
        version: {type: integer, nullable: true}
    Hotspot:
      type: object
      required: [position, title]
      properties:
        id: {type: integer, readOnly: true}
        position: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: finite, model units}
        normal: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: non-zero, stored normalised}
        title: {type: string, minLength: 1, maxLength: 200}
        body: {type: string, maxLength: 20000, description: plain text or Markdown; HTML tags are removed}
        kind: {type: string, enum: [text, image, link, model]}
        target: {type: string, nullable: true, description: "http(s) URL for image/link, a model id for model, none for text"}
        ordinal: {type: integer, description: display order}
        revision: {type: integer, readOnly: true}
        updated: {type: integer, readOnly: true, description: ms since the epoch}
    Layout:
      type: object
      additionalProperties: false
      properties:
        version: {type: integer, enum: [1]}
        title: {type: string, maxLength: 200}
        panels:
          type: array
          maxItems: 64
          items:
            type: object
            required: [id, kind]
            properties:
              id: {type: string}
              kind: {type: string, enum: [viewer, text, image, hotspots, models]}
              title: {type: string}
              model: {type: integer}
              text: {type: string}
              src: {type: string}
              x: {type: number, minimum: 0, maximum: 1}
              y: {type: number, minimum: 0, maximum: 1}
              w: {type: number, minimum: 0, maximum: 1}
              h: {type: number, minimum: 0, maximum: 1}
        sync: {type: array, items: {type: array, items: {type: string}}, description: groups of panel ids whose views move together}
        buttons:
          type: array
          maxItems: 64
          items:
            type: object
            required: [label, action]
            properties:
              label: {type: string}
              action: {type: string, enum: [resetView, toggleHotspots, toggleLight, toggleAttribute, link]}
              target: {type: string}
              panel: {type: string}
security: []
paths:
  /api/health:
    get:
      summary: liveness and version
      responses:
        "200": {description: '{"status":"ok","version":"0.1.0","api":1}'}
  /api/models:
    get:
      summary: list models (private ones only with a token)
      responses:
        "200": {description: '{"models":[Model]}'}
    post:
      summary: create a model (staff)
      security: [{bearer: []}]
      requestBody:
        content:
          application/json:
            schema:
              type: object
              required: [name]
              properties:
                name: {type: string, minLength: 1, maxLength: 200}
                scene: {type: object}
                public: {type: boolean, default: true}
      responses:
        "201": {description: the Model}
        "400": {description: invalid name or scene (message names the field)}
        "415": {description: not application/json}
  /api/models/{id}:
    get:
      summary: one model (viewer*)
      responses:
        "200": {description: the Model}
        "404": {description: no such model}
  /api/models/{id}/mesh:
    put:
      summary: upload the mesh, streamed and hashed (staff); queues a bake
      security: [{bearer: []}]
      parameters:
        - {name: filename, in: query, schema: {type: string}, description: "letters, digits, . - _"}
      requestBody:
        content:
          application/octet-stream: {}
          model/ply: {}
          model/obj: {}
          model/stl: {}
          text/plain: {}
      responses:
        "202": {description: '{"job":N,"upload":{"id","sha256","size"}}'}
        "413": {description: over the upload limit}
        "415": {description: wrong content type}
  /api/models/{id}/photos/{name}:
    put:
      summary: upload one photo (staff)
      security: [{bearer: []}]
      requestBody:
        content:
          image/jpeg: {}
          image/png: {}
          image/tiff: {}
          image/x-exr: {}
      responses:
        "201": {description: '{"upload":{...}}'}
  /api/models/{id}/cameras:
    put:
      summary: upload the camera registration (staff)
      security: [{bearer: []}]
      requestBody:
        content:
          application/json: {}
          text/plain: {}
      responses:
        "201": {description: '{"upload":{...}}'}
  /api/models/{id}/attach:
    post:
      summary: attach a completed (tus) upload as mesh, photo or cameras (staff); a mesh queues a bake
      security: [{bearer: []}]
      requestBody:
        content:
          application/json:
            schema:
              type: object
              required: [upload]
              properties:
                upload: {type: string}
                as: {type: string, enum: [mesh, photo, cameras], default: mesh}
                name: {type: string}
                filename: {type: string}
      responses:
        "202": {description: '{"job":N,"upload":{...}} for a mesh'}
        "200": {description: '{"upload":{...}} for a photo or cameras'}
        "409": {description: the upload is not complete}
  /api/models/{id}/bake:
    post:
      summary: queue a bake of the model's inputs, optionally with a new scene (staff)
      security: [{bearer: []}]
      requestBody:
        required: false
        content:
          application/json:
            schema: {type: object, properties: {scene: {type: object}}}
      responses:
        "202": {description: '{"job":N}'}
        "409": {description: the model has no mesh}
  /api/models/{id}/color:
    get:
      summary: the colour quality report of the current version (viewer*) and the staff adjustments
      description: |
        Thesis §3.6. `images` is the per-photo report of the current version's bakeColor stage
        (from the job that baked it), in camera order; `adjustments` is the model's scene
        `effects.color.images` now (what the next bake uses; a queued or running re-bake has not
        published it yet). `report` and `images` are null / empty until a version was baked with
        `effects.color`, photos and cameras.
      responses:
        "200":
          description: the report
          content:
            application/json:
              schema:
                type: object
                properties:
                  model: {type: integer}
                  version: {type: integer, nullable: true}
                  state: {type: string, enum: [empty, queued, running, ready, failed]}
                  job: {type: integer, nullable: true, description: the latest job}
                  adjustments: {type: object, description: 'effects.color.images of the current scene, by photo name'}
                  report: {type: object, nullable: true, description: 'bakeColor metrics (points, coveredPoints, seconds*) without images'}
                  images:
                    type: array
                    items:
                      type: object
                      properties:
                        photo: {type: string, description: the photo name (the key of effects.color.images)}
                        image: {type: string, description: the camera's image name}
                        points: {type: integer, description: vertices this photo contributes to}
                        meanWeight: {type: number}
                        minWeight: {type: number}
                        maxWeight: {type: number}
                        weight: {type: number, enum: [1, 0.5, 0.25], description: the weight staff set}
                        weightScale: {type: number, description: the weight factor applied (camera file x staff; 0 when excluded)}
                        excluded: {type: boolean}
                        adjusted: {type: boolean, description: the scene has an entry for this photo}
                        coherenceDeltaE: {type: number, description: weighted mean ΔE*ab of its samples against the blend}
                        flagged: {type: boolean}
                        appliedCorrection: {type: array, nullable: true, items: {type: array, items: {type: number}}, description: 4x4 XYZ matrix applied to its pixels}
                        correction:
                          type: object
                          description: the correction proposed for a flagged photo (never applied unless staff apply it)
                          properties:
                            status: {type: string, enum: [proposed, regularised, refused]}
                            space: {type: string, enum: [XYZ]}
                            matrix: {type: array, items: {type: array, items: {type: number}}}
                            conditionNumber: {type: number, nullable: true}
                            ridge: {type: number}
                            reason: {type: string}
        "404": {description: unknown model}
  /api/models/{id}/color/images/{name}:
    put:
      summary: adjust one photo of the colour bake and re-bake (staff); only bakeColor re-runs
      description: |
        Updates the model's scene `effects.color.images[name]` (members not given keep their
        value; defaults are dropped from the canonical scene) and queues a bake. `correction`
        is `"proposed"` (copy the matrix the current report proposes), `null` (remove), or 16
        numbers (row-major 4x4 affine in XYZ, last row 0 0 0 1).
      security: [{bearer: []}]
      parameters:
        - {name: name, in: path, required: true, schema: {type: string}, description: a photo name of the model}
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              minProperties: 1
              properties:
                weight: {type: number, enum: [1, 0.5, 0.25]}
                excluded: {type: boolean}
                correction:
                  nullable: true
                  oneOf:
                    - {type: string, enum: [proposed]}
                    - {type: array, items: {type: number}, minItems: 16, maxItems: 16}
      responses:
        "202": {description: '{"job":N,"photo":name,"adjustment":{...the canonical entry}}'}
        "400": {description: invalid value (the message names the field)}
        "404": {description: unknown model or no photo of that name}
        "409": {description: the model has no colour report yet, or the report proposes no correction for this photo}
  /api/models/{id}/versions/{version}/index.json:
    get:
      summary: the index of a published version (viewer*); strong ETag, immutable, gzip
      responses:
        "200": {description: 'index JSON (DESIGN.md "HTTP API v1")'}
        "304": {description: If-None-Match matched}
  /api/models/{id}/versions/{version}/nodes/{node}:
    get:
      summary: one node's chunk (viewer*); strong ETag, immutable, Range
      parameters:
        - {name: Range, in: header, schema: {type: string}, description: "bytes=a-b | bytes=a- | bytes=-n"}
      responses:
        "200": {description: application/octet-stream}
        "206": {description: the requested range, with Content-Range}
        "304": {description: If-None-Match matched}
        "416": {description: range not satisfiable}
  /api/models/{id}/hotspots:
    get:
      summary: hot spots in display order (viewer*)
      responses:
        "200": {description: '{"hotspots":[Hotspot]} with an ETag of the list'}
    post:
      summary: create a hot spot (staff)
      security: [{bearer: []}]
      requestBody:
        content:
          application/json:
            schema: {$ref: "#/components/schemas/Hotspot"}
      responses:
        "201": {description: the Hotspot, ETag "h<id>-r<revision>"}
        "400": {description: validation error naming the field}
  /api/models/{id}/hotspots/{hid}:
    get:
      summary: one hot spot (viewer*), with its ETag
      responses:
        "200": {description: the Hotspot}
    put:
      summary: replace a hot spot (staff); If-Match with its ETag is required
      security: [{bearer: []}]
      requestBody:
        content:
          application/json:
            schema: {$ref: "#/components/schemas/Hotspot"}
      responses:
        "200": {description: the updated Hotspot, new ETag}
        "412": {description: the hot spot changed since that ETag (someone else edited it)}
        "428": {description: no If-Match}
    delete:
      summary: delete a hot spot (staff); If-Match required
      security: [{bearer: []}]
      responses:
        "204": {description: deleted}
        "412": {description: changed since that ETag}
  /api/models/{id}/layout:
    get:
      summary: the viewer layout (viewer*), with its ETag
      responses:
        "200": {description: the Layout}
        "404": {description: no layout stored}
    put:
      summary: store the layout (staff); If-Match required once one exists
      security: [{bearer: []}]
      requestBody:
        content:
          application/json:
            schema: {$ref: "#/components/schemas/Layout"}
      responses:
        "200": {description: the stored Layout, new ETag}
        "412": {description: changed since that ETag}
        "428": {description: no If-Match while a layout exists}
  /api/jobs/{job}:
    get:
      summary: job state, stage, progress and per-stage timings (staff)
      security: [{bearer: []}]
      responses:
        "200": {description: the Job}
    delete:
      summary: cancel a queued or running job (staff)
      security: [{bearer: []}]
      responses:
        "200": {description: the cancelled Job}
        "409": {description: already finished}
  /api/uploads:
    options:
      summary: tus 1.0 discovery (Tus-Version, Tus-Extension creation,termination, Tus-Max-Size)
      responses:
        "204": {description: tus headers}
    post:
      summary: tus creation (staff); Upload-Length, optional Upload-Metadata (filename)
      security: [{bearer: []}]
      responses:
        "201": {description: Location /api/uploads/{upload}}
        "412": {description: no Tus-Resumable 1.0.0}
        "413": {description: Upload-Length over the limit}
  /api/uploads/{upload}:
    head:
      summary: tus offset (staff); Upload-Offset, Upload-Length, Cache-Control no-store
      security: [{bearer: []}]
      responses:
        "200": {description: offsets in headers}
    patch:
      summary: tus append (staff); Content-Type application/offset+octet-stream, Upload-Offset
      security: [{bearer: []}]
      responses:
        "204": {description: new Upload-Offset}
        "409": {description: Upload-Offset differs from the stored offset}
        "415": {description: wrong content type}
    delete:
      summary: tus termination (staff)
      security: [{bearer: []}]
      responses:
        "204": {description: removed}
  /api/ws:
    get:
      summary: WebSocket (upgrade); job push and prioritised chunk requests
      description: |
        Token via Authorization or ?token=. Client text messages:
        {"type":"subscribe","job":N} (staff), {"type":"unsubscribe","job":N},
        {"type":"request","id":R,"url":"/api/models/1/versions/1/nodes/7","priority":P},
        {"type":"cancel","id":R}. Server: {"type":"job","job":Job} on every change;
        chunks as binary messages [u32 little-endian header length][header JSON
        {"type":"chunk","id","url","etag","bytes"}][chunk bytes]; failures as
        {"type":"error","id","status","message"}. Highest priority first; one message in flight.
      responses:
        "101": {description: switching protocols}
        "426": {description: not an upgrade request}
  /:
    get:
      summary: the web client (model list)
      responses:
        "200": {description: index.html}
  /view/{id}:
    get:
      summary: the web client (viewer of one model)
      responses:
        "200": {description: index.html}
  /upload:
    get:
      summary: the web client (upload page)
      responses:
        "200": {description: upload.html or index.html}
