openapi: 3.0.3
info:
  title: Patina HTTP API
  version: "1"
  description: |
    DESIGN.md "HTTP API v1" as patina-server implements it (server/README.md).
    Errors are JSON `{"error": {"code", "message"}}` with the HTTP status of their class
    (400 invalid_argument, 401 unauthorized, 403 forbidden, 404 not_found, 409 conflict,
    412/428 preconditions, 413 too large, 415 content type, 416 range, 426 upgrade required,
    500 internal). Tokens are `Authorization: Bearer <token>`; roles viewer < staff < admin.
    A token that is given must be known, on every route, public ones included (else 401).
    The web pages sign in instead (POST /api/session): the HttpOnly `patina_session` cookie then
    authenticates every route as its token. A write with that cookie must carry `X-CSRF-Token`
    (the `patina_csrf` cookie's value) and any request with it an Origin of this server, else
    403 naming why; a cookie of a revoked or expired token is 401 (and cleared), one of an ended
    session is no credential. Bearer requests need neither.
    "viewer*" routes are open for public models and need a viewer token for private ones.
    JSON responses are gzip-compressed when the client accepts it.

    Answered before any route is chosen, so listed here and not under each operation: 400 for
    a malformed request or a path with dot segments, 404 for a path no route serves, 405 for a
    method a path does not allow, 431 for a header over the limit, 503 when the server has too
    many connections, and 204 for a CORS preflight (OPTIONS with Access-Control-Request-Method).
    Any route answers 503 {"error":{"code":"unavailable"}} with Retry-After while its PostgreSQL
    catalog cannot be reached (restarting, connection cut); the same request succeeds later.
    Every GET route also answers HEAD (the same status and headers, no body).

    tests/unit/server/openapi_test.cpp checks that every route below is registered and vice
    versa; tests/contract/ lints this file with Redocly and walks every route through Stoplight
    Prism's validating proxy in front of a real server.
  license:
    name: Proprietary
    url: https://example.invalid/patina/license
servers:
  - url: http://127.0.0.1:8080
security: []
tags:
  - name: service
    description: health and the web client
  - name: models
    description: models, their inputs and bakes
  - name: versions
    description: published versions (index and chunks)
  - name: hotspots
    description: hot spots of a model
  - name: layouts
    description: the viewer layout of a model
  - name: color
    description: the colour quality report and staff adjustments
  - name: jobs
    description: bake jobs
  - name: prints
    description: technical prints (orthographic TIFF at a stated scale, sections, SVG profiles)
  - name: exports
    description: "a published version in formats other tools read: a GLB of a cut, a 3D Tiles 1.1 tileset (docs/export.md)"
  - name: admin
    description: token lifecycle and the audit log (DESIGN.md "Staff and admin"), admin tokens only
  - name: uploads
    description: resumable uploads (tus 1.0 core with creation and termination)
paths:
  /api/health:
    get:
      operationId: getHealth
      tags: [service]
      summary: liveness and version
      responses:
        "200":
          description: the server is up
          content:
            application/json:
              schema:
                type: object
                required: [status, version, api]
                properties:
                  status: {type: string, enum: [ok]}
                  version: {type: string, example: 0.1.0}
                  api: {type: integer, enum: [1]}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /api/models:
    get:
      operationId: listModels
      tags: [models]
      summary: list models (private ones only with a token)
      security: [{}, {bearer: []}]
      responses:
        "200":
          description: the models
          content:
            application/json:
              schema:
                type: object
                required: [models]
                properties:
                  models: {type: array, items: {$ref: "#/components/schemas/Model"}}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "500": {$ref: "#/components/responses/Internal"}
    post:
      operationId: createModel
      tags: [models]
      summary: create a model (staff)
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [name]
              properties:
                name: {type: string, minLength: 1, maxLength: 200, description: no control characters}
                scene: {$ref: "#/components/schemas/Scene"}
                public: {type: boolean, default: true}
      responses:
        "201":
          description: the created model
          headers:
            Location: {$ref: "#/components/headers/Location"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Model"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: getModel
      tags: [models]
      summary: one model (viewer*)
      security: [{}, {bearer: []}]
      description: >-
        A private model answers an anonymous client 401 with error code "private" (and nothing else
        about it), so the viewer can offer to sign in; every data route of a private model answers
        an anonymous client 404, as for a model that does not exist.
      responses:
        "200":
          description: the model
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Model"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
    patch:
      operationId: patchModel
      tags: [models]
      summary: rename a model and/or make it public or private (staff)
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              minProperties: 1
              properties:
                name: {type: string, minLength: 1, maxLength: 200, description: no control characters}
                visibility: {type: string, enum: [public, private]}
      responses:
        "200":
          description: the model as changed
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Model"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
    delete:
      operationId: deleteModel
      tags: [models]
      summary: delete a model (staff)
      description: >-
        Its versions, jobs, prints, hot spots, layout, bake cache and the uploads no other model
        names go; an upload another model uses stays. The catalog rows go first, in one
        transaction, then the files; what an interrupted delete leaves is swept. The id is never
        given to another model.
      security: [{bearer: []}]
      responses:
        "204": {description: deleted}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/thumbnail.png:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: getThumbnail
      tags: [models]
      summary: the current version's thumbnail (viewer*); ETag, revalidated (no-cache)
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: a 256 x 256 PNG (grey or RGB) rendered by the worker at publish
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            image/png:
              schema: {$ref: "#/components/schemas/Binary"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions/{version}/thumbnail.png:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - {$ref: "#/components/parameters/VersionNumber"}
    get:
      operationId: getVersionThumbnail
      tags: [versions]
      summary: a published version's thumbnail (viewer*); strong ETag, immutable
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: a 256 x 256 PNG (grey or RGB)
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            image/png:
              schema: {$ref: "#/components/schemas/Binary"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/mesh:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    put:
      operationId: putMesh
      tags: [models]
      summary: upload the mesh, streamed and hashed (staff); queues a bake
      security: [{bearer: []}]
      parameters:
        - name: filename
          in: query
          description: "the file name (its extension picks the format: .ply, .obj, .stl); letters, digits, '.', '-', '_'"
          schema: {type: string, default: mesh, maxLength: 100}
      requestBody:
        required: true
        description: >-
          the whole file (PLY, OBJ or STL; sniffed from its bytes), streamed to disk; or a scan of
          several files (OBJ + MTL + textures, PLY + TextureFile) as one ZIP, checked when the body
          ends (400 naming the entry for traversal names, symlinks, zip-bomb ratios or sizes, no or
          several meshes; nothing is stored)
        content:
          application/octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
          application/zip:
            schema: {$ref: "#/components/schemas/Binary"}
          application/x-zip-compressed:
            schema: {$ref: "#/components/schemas/Binary"}
          model/ply:
            schema: {$ref: "#/components/schemas/Binary"}
          model/obj:
            schema: {$ref: "#/components/schemas/Binary"}
          model/stl:
            schema: {$ref: "#/components/schemas/Binary"}
          application/sla:
            schema: {$ref: "#/components/schemas/Binary"}
          text/plain:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "202":
          description: stored; a bake is queued
          content:
            application/json:
              schema:
                type: object
                required: [job, upload]
                properties:
                  job: {type: integer, description: the queued job}
                  upload: {$ref: "#/components/schemas/StoredFile"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/scan-files/{name}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - name: name
        in: path
        required: true
        description: "the file's name as the mesh names it (an OBJ's mtllib, an MTL's map_Kd, a PLY's TextureFile); letters, digits, '.', '-', '_'"
        schema: {type: string, maxLength: 100}
    put:
      operationId: putScanFile
      tags: [models]
      summary: upload one of the scan's other files (staff), staged beside the mesh at bake time
      description: >-
        A texture or material library of a scan uploaded file by file (issue 16; a ZIP mesh upload
        carries them instead). The next bake's ingest resolves the mesh's references among these
        files; one the mesh names that is not here fails the bake naming it.
      security: [{bearer: []}]
      requestBody:
        required: true
        description: the file, streamed to disk
        content:
          application/octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
          image/png:
            schema: {$ref: "#/components/schemas/Binary"}
          image/jpeg:
            schema: {$ref: "#/components/schemas/Binary"}
          text/plain:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "201":
          description: stored as one of the scan's files
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StoredUpload"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/photos/{name}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - name: name
        in: path
        required: true
        description: "the photo's name as the camera registration names it; letters, digits, '.', '-', '_'"
        schema: {type: string, maxLength: 100}
    put:
      operationId: putPhoto
      tags: [models]
      summary: upload one photo (staff)
      security: [{bearer: []}]
      requestBody:
        required: true
        description: the image file, streamed to disk
        content:
          image/jpeg:
            schema: {$ref: "#/components/schemas/Binary"}
          image/png:
            schema: {$ref: "#/components/schemas/Binary"}
          image/tiff:
            schema: {$ref: "#/components/schemas/Binary"}
          image/x-exr:
            schema: {$ref: "#/components/schemas/Binary"}
          application/octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "201":
          description: stored as one of the model's photos
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StoredUpload"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/cameras:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    put:
      operationId: putCameras
      tags: [models]
      summary: upload the camera registration (staff), checked when it arrives
      description: >
        One registration per model: Patina camera JSON, or a COLMAP text model or a Bundler pair,
        sent either as a JSON envelope of the tool's files by name or as multipart/form-data with
        one part per file (`curl -F f=@sparse/0/cameras.txt -F f=@sparse/0/images.txt -F
        f=@sparse/0/points3D.txt`). Parsed and validated at upload: a malformed registration is
        400 naming the file inside it and the line, and no message names a path on the server.
        The answer lists the photos the cameras name that the model has and those it lacks
        (upload them with PUT /api/models/{id}/photos/{name} before the bake), and the model's
        photos no camera names (the colour bake fails on them).
      security: [{bearer: []}]
      requestBody:
        required: true
        description: the registration (at most 64 MiB)
        content:
          application/json:
            schema:
              oneOf:
                - type: object
                  description: Patina camera JSON (protocol/README.md "Camera registrations")
                  required: [version, cameras]
                  properties:
                    version: {type: integer, enum: [1]}
                    cameras: {type: array, items: {type: object}}
                - type: object
                  required: [colmap]
                  additionalProperties: false
                  properties:
                    colmap:
                      type: object
                      required: [cameras.txt, images.txt]
                      additionalProperties: false
                      properties:
                        cameras.txt: {type: string}
                        images.txt: {type: string}
                        points3D.txt: {type: string, description: "accepted, not read"}
                - type: object
                  required: [bundler]
                  additionalProperties: false
                  properties:
                    bundler:
                      type: object
                      required: [bundle.out, list.txt]
                      additionalProperties: false
                      properties:
                        bundle.out: {type: string}
                        list.txt: {type: string}
          multipart/form-data:
            schema:
              type: object
              description: >
                The tool's files, one part each, known by the part's file name (its last path
                component) or, without one, by the part's name: cameras.txt + images.txt
                (+ points3D.txt, skipped as it streams: not read, and not counted in the 64 MiB)
                of COLMAP, bundle.out + list.txt of Bundler, or one Patina *.json. Stored as the
                JSON envelope of the same files. Any other set of files is 400 naming them; a
                body cut off before its closing boundary is 400.
              additionalProperties: {type: string, format: binary}
          text/plain:
            schema: {$ref: "#/components/schemas/Binary"}
          application/octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "201":
          description: stored as the model's cameras
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StoredRegistration"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/probes:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: listProbes
      tags: [models]
      summary: the model's captured sky probes, by time (staff)
      description: >-
        What PUT /api/models/{id}/probes/{name} stored; a bake whose scene has
        effects.sky.probes "upload" lights its sun steps with them (protocol/README.md "Sky probes").
      security: [{bearer: []}]
      responses:
        "200":
          description: the probes, earliest first
          content:
            application/json:
              schema:
                type: object
                required: [probes]
                properties:
                  probes:
                    type: array
                    items: {$ref: "#/components/schemas/SkyProbe"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/probes/{name}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - name: name
        in: path
        required: true
        description: >-
          the probe's file name, which gives its local time (sun.timeZone's clock): HHMM.exr,
          HH-MM.exr, HHMM.hdr or HH-MM.hdr (extension in either case), 00:00 to 24:00, e.g. 0630.exr
        schema: {type: string, pattern: "^[0-9]{2}-?[0-9]{2}\\.([eE][xX][rR]|[hH][dD][rR])$"}
    put:
      operationId: putProbe
      tags: [models]
      summary: upload one captured sky probe (staff)
      description: >-
        An HDR latitude-longitude image (OpenEXR or Radiance .hdr; protocol/README.md "Sky probe
        files"), checked when it arrives: a probe that is not a floating-point image twice as wide as
        high, at least 16x8, with every value finite and >= 0 is answered 400 with a message naming
        the file and why, and nothing is stored. A second probe for the time of another name is 409.
        Uploading under a name the model already has replaces that probe. No bake is queued.
      security: [{bearer: []}]
      requestBody:
        required: true
        description: the image file, streamed to disk
        content:
          image/x-exr:
            schema: {$ref: "#/components/schemas/Binary"}
          image/vnd.radiance:
            schema: {$ref: "#/components/schemas/Binary"}
          application/octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "201":
          description: stored as one of the model's sky probes
          content:
            application/json:
              schema:
                type: object
                required: [upload, probe]
                properties:
                  upload: {$ref: "#/components/schemas/StoredFile"}
                  probe:
                    type: object
                    required: [name, time, width, height]
                    properties:
                      name: {type: string}
                      time: {type: string, pattern: "^[0-9]{2}:[0-9]{2}$"}
                      width: {type: integer, minimum: 16}
                      height: {type: integer, minimum: 8}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
    delete:
      operationId: deleteProbe
      tags: [models]
      summary: remove one of the model's sky probes (staff)
      security: [{bearer: []}]
      responses:
        "204": {description: removed}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/attach:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    post:
      operationId: attachUpload
      tags: [models]
      summary: attach a completed (tus) upload as mesh, photo or cameras (staff); a mesh queues a bake
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [upload]
              properties:
                upload: {type: string, description: the tus upload id}
                as: {type: string, enum: [mesh, photo, cameras], default: mesh}
                name: {type: string, description: "the photo's name (as photo; default the upload's file name)"}
                filename: {type: string, description: "the mesh file name (as mesh; default the upload's file name)"}
      responses:
        "200":
          description: attached as a photo or the cameras
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StoredUpload"}
        "202":
          description: attached as the mesh; a bake is queued
          content:
            application/json:
              schema:
                type: object
                required: [job, upload]
                properties:
                  job: {type: integer}
                  upload: {$ref: "#/components/schemas/StoredFile"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/bake:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    post:
      operationId: bakeModel
      tags: [models]
      summary: queue a bake of the model's inputs, optionally with a new scene (staff)
      security: [{bearer: []}]
      requestBody:
        required: false
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              properties:
                scene: {$ref: "#/components/schemas/Scene"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "202":
          description: a bake is queued
          content:
            application/json:
              schema:
                type: object
                required: [job]
                properties:
                  job: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/color:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: getColorReport
      tags: [color]
      summary: the colour quality report of the current version (viewer*) and the staff adjustments
      description: |
        Thesis §3.6. `images` is the per-photo report of the current version's bakeColor stage
        (from the job that baked it), in camera order; `adjustments` is the model's scene
        `effects.color.images` now (what the next bake uses; a queued or running re-bake has not
        published it yet). `report` and `images` are null / empty until a version was baked with
        `effects.color`, photos and cameras.
      security: [{}, {bearer: []}]
      responses:
        "200":
          description: the report
          content:
            application/json:
              schema: {$ref: "#/components/schemas/ColorReport"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/color/images/{name}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - name: name
        in: path
        required: true
        description: a photo name of the model
        schema: {type: string}
    put:
      operationId: putColorImage
      tags: [color]
      summary: adjust one photo of the colour bake and re-bake (staff); only bakeColor re-runs
      description: |
        Updates the model's scene `effects.color.images[name]` (members not given keep their
        value; defaults are dropped from the canonical scene) and queues a bake. `correction`
        is `"proposed"` (copy the matrix the current report proposes), `null` (remove), or 16
        numbers (row-major 4x4 affine in XYZ, last row 0 0 0 1).
      security: [{bearer: []}]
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
                  oneOf:
                    - {type: string, nullable: true, enum: [proposed], description: "\"proposed\" (copy the proposed matrix), or null (remove the correction)"}
                    - {type: array, items: {type: number}, minItems: 16, maxItems: 16, description: "row-major 4x4 affine in XYZ"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "202":
          description: the adjustment is stored and a bake is queued
          content:
            application/json:
              schema:
                type: object
                required: [job, photo, adjustment]
                properties:
                  job: {type: integer}
                  photo: {type: string}
                  adjustment: {type: object, description: "the canonical entry of effects.color.images for this photo"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions/{version}/index.json:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - {$ref: "#/components/parameters/VersionNumber"}
    get:
      operationId: getIndex
      tags: [versions]
      summary: the index of a published version (viewer*); strong ETag, immutable, gzip
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: the index (DESIGN.md "HTTP API v1")
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Index"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions/{version}/nodes/{node}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - {$ref: "#/components/parameters/VersionNumber"}
      - name: node
        in: path
        required: true
        description: the node id (the index's `nodes[].url` is relative to the index)
        schema: {type: integer, minimum: 0}
    get:
      operationId: getChunk
      tags: [versions]
      summary: one node's chunk (viewer*); strong ETag, immutable, Range
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
        - name: Range
          in: header
          description: "one range: bytes=a-b, bytes=a- or bytes=-n"
          schema: {type: string}
        - name: If-Range
          in: header
          description: the chunk's ETag; a Range is honoured only while it matches
          schema: {type: string}
      responses:
        "200":
          description: the chunk (standalone Draco bitstreams, one per patch)
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            application/octet-stream:
              schema: {$ref: "#/components/schemas/Binary"}
        "206":
          description: the requested range
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Content-Range:
              required: true
              description: "bytes a-b/size"
              schema: {type: string}
          content:
            application/octet-stream:
              schema: {$ref: "#/components/schemas/Binary"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "416":
          description: the range is not satisfiable
          headers:
            Content-Range:
              required: true
              description: "bytes */size"
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions/{version}/chunks.pack:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - {$ref: "#/components/parameters/VersionNumber"}
    get:
      operationId: getChunkPack
      tags: [versions]
      summary: "the chunk pack of a patina-model/2 version (viewer*): every node's chunk at its index offset; strong ETag, immutable, Range (the same file nginx or a CDN serves)"
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
        - name: Range
          in: header
          description: "one range: bytes=a-b, bytes=a- or bytes=-n; several ranges get the whole pack"
          schema: {type: string}
        - name: If-Range
          in: header
          description: the pack's ETag; a Range is honoured only while it matches
          schema: {type: string}
      responses:
        "200":
          description: the whole pack
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            application/octet-stream:
              schema: {$ref: "#/components/schemas/Binary"}
        "206":
          description: the requested range
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Content-Range:
              required: true
              description: "bytes a-b/size"
              schema: {type: string}
          content:
            application/octet-stream:
              schema: {$ref: "#/components/schemas/Binary"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "416":
          description: the range is not satisfiable
          headers:
            Content-Range:
              required: true
              description: "bytes */size"
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: listVersions
      tags: [versions]
      summary: "the model's published versions (staff), oldest first, with the one being served marked current"
      security: [{bearer: []}]
      responses:
        "200":
          description: every version of the model
          headers:
            Cache-Control: {description: "no-store (the current version changes)", schema: {type: string}}
          content:
            application/json:
              schema:
                type: array
                items: {$ref: "#/components/schemas/VersionEntry"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions/{version}/current:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - {$ref: "#/components/parameters/VersionNumber"}
    post:
      operationId: setCurrentVersion
      tags: [versions]
      summary: "roll back or forward (staff): makes the version the one the model serves; its index and chunk URLs are unchanged and stay immutable"
      security: [{bearer: []}]
      responses:
        "200":
          description: the version, now current
          content:
            application/json:
              schema: {$ref: "#/components/schemas/VersionEntry"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/hotspots:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: listHotspots
      tags: [hotspots]
      summary: hot spots in display order (viewer*), with an ETag of the list
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: the hot spots
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema:
                type: object
                required: [hotspots]
                properties:
                  hotspots: {type: array, items: {$ref: "#/components/schemas/Hotspot"}}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
    post:
      operationId: createHotspot
      tags: [hotspots]
      summary: create a hot spot (staff)
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/HotspotInput"}
      responses:
        "201":
          description: the created hot spot
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Location: {$ref: "#/components/headers/Location"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Hotspot"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/hotspots/{hid}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - name: hid
        in: path
        required: true
        description: the hot spot id
        schema: {type: integer, minimum: 1}
    get:
      operationId: getHotspot
      tags: [hotspots]
      summary: one hot spot (viewer*), with its ETag
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: the hot spot
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Hotspot"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
    put:
      operationId: updateHotspot
      tags: [hotspots]
      summary: replace a hot spot (staff); If-Match with its ETag is required
      security: [{bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/HotspotInput"}
      responses:
        "200":
          description: the updated hot spot, with its new ETag
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Hotspot"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "428": {$ref: "#/components/responses/PreconditionRequired"}
        "500": {$ref: "#/components/responses/Internal"}
    delete:
      operationId: deleteHotspot
      tags: [hotspots]
      summary: delete a hot spot (staff); If-Match with its ETag is required
      security: [{bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      responses:
        "204": {description: deleted}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
        "428": {$ref: "#/components/responses/PreconditionRequired"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/images:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    post:
      operationId: uploadHotspotImage
      tags: [hotspots]
      summary: "upload an image for image hot spots (staff): PNG, JPEG or WebP by its first bytes (not its Content-Type), at most 8 MiB; stored through the blob store under its SHA-256"
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          image/png:
            schema: {$ref: "#/components/schemas/Binary"}
          image/jpeg:
            schema: {$ref: "#/components/schemas/Binary"}
          image/webp:
            schema: {$ref: "#/components/schemas/Binary"}
          application/octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "201":
          description: "stored; `url` is the image hot spot's `target`"
          headers:
            Location: {$ref: "#/components/headers/Location"}
          content:
            application/json:
              schema:
                type: object
                required: [image]
                properties:
                  image:
                    type: object
                    required: [url, sha256, size, type]
                    properties:
                      url: {type: string, example: "/api/models/1/images/0123…ef.png"}
                      sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
                      size: {type: integer, minimum: 1}
                      type: {type: string, enum: [image/png, image/jpeg, image/webp]}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/images/{name}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - name: name
        in: path
        required: true
        description: "<sha256>.png|jpg|webp, as the upload answered"
        schema: {type: string, pattern: "^[0-9a-f]{64}\\.(png|jpg|webp)$"}
    get:
      operationId: getHotspotImage
      tags: [hotspots]
      summary: "an uploaded hot-spot image (viewer*); strong ETag, immutable (named by its content)"
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: the image
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            image/png:
              schema: {$ref: "#/components/schemas/Binary"}
            image/jpeg:
              schema: {$ref: "#/components/schemas/Binary"}
            image/webp:
              schema: {$ref: "#/components/schemas/Binary"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/layout:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: getLayout
      tags: [layouts]
      summary: the viewer layout (viewer*), with its ETag
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
        - name: default
          in: query
          description: "1: a model without a layout answers 200 with the default document ({\"version\":1}) and the ETag of revision 0 (a PUT with it as If-Match succeeds only while none is stored) instead of 404"
          schema: {type: string, enum: ["1"]}
      responses:
        "200":
          description: the layout
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Layout"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
    put:
      operationId: putLayout
      tags: [layouts]
      summary: store the layout (staff); If-Match with its ETag is required once one exists
      security: [{bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfMatch"}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/Layout"}
      responses:
        "200":
          description: the stored layout, with its new ETag
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Layout"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "412": {$ref: "#/components/responses/PreconditionFailed"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "428": {$ref: "#/components/responses/PreconditionRequired"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/prints:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    post:
      operationId: createPrint
      tags: [prints]
      summary: queue a technical print of a published version (staff)
      description: |
        DESIGN.md "Inspection tools", issue 14: an orthographic view at a stated scale rendered by a
        worker from the version's full-resolution surface, as a tiled TIFF (XResolution/YResolution
        in px/cm = 10 / mmPerPixel), a PNG preview, a sidecar JSON and one SVG profile per section.
        400 names the field (zero or non-finite vectors, up parallel to the direction, unknown
        style, extent <= 0, more than 40,000 px a side or 1.6e9 samples); 404 for a version that
        does not exist; 409 for a model with no published version, or a style needing an attribute
        (color, ao) the version lacks.
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/PrintRequest"}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "202":
          description: the print and the job that renders it
          content:
            application/json:
              schema:
                type: object
                required: [print]
                properties:
                  print:
                    type: object
                    required: [id, job]
                    properties:
                      id: {type: integer}
                      job: {type: integer}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/prints/{pid}:
    parameters:
      - {$ref: "#/components/parameters/PrintId"}
    get:
      operationId: getPrint
      tags: [prints]
      summary: a print, its job's state and, once done, its files' URLs (staff)
      security: [{bearer: []}]
      responses:
        "200":
          description: the print
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Print"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/export.glb:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
    get:
      operationId: getExportGlb
      tags: [exports]
      summary: "the cut at geometric error E of a published version as one Draco-compressed GLB (viewer*): 202 with its export job until a worker has written it"
      description: |
        DESIGN.md "Inspection tools", issue 16 (docs/export.md): the cut the viewer draws at error E
        with no view and no budget (web-client/src/core/CutSelector.js), positions in metres with
        the origin in the node translation, COLOR_0 and the baked attributes (_COVERAGE, _AO,
        _SH<j>, _DEVIATION), units and provenance in asset.extras.patina. The server never decodes
        geometry: the first request queues an export job (every error naming the same cut shares
        it), later ones answer 202 while it runs, then the file, immutable. A failed export job
        answers 500 with its error.
      security: [{}, {bearer: []}]
      parameters:
        - name: error
          in: query
          description: the geometric error in model units, >= 0 (default 0, the full-resolution scan)
          schema: {type: number, minimum: 0}
        - name: version
          in: query
          description: a published version number (default the current one)
          schema: {type: integer, minimum: 1}
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: the GLB (Content-Disposition names a download file)
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            model/gltf-binary:
              schema: {$ref: "#/components/schemas/Binary"}
        "202": {$ref: "#/components/responses/ExportPending"}
        "304": {$ref: "#/components/responses/NotModified"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/models/{id}/versions/{version}/tiles/{name}:
    parameters:
      - {$ref: "#/components/parameters/ModelId"}
      - {$ref: "#/components/parameters/VersionNumber"}
      - name: name
        in: path
        required: true
        description: "tileset.json or a tile's content n<node>.glb (the URIs tileset.json names)"
        schema: {type: string}
    get:
      operationId: getTile
      tags: [exports]
      summary: "the version as a 3D Tiles 1.1 tileset (viewer*): tileset.json (202 with its export job until written) and its GLB tiles"
      description: |
        Issue 16 (docs/export.md): one tile per node of the patch DAG, REPLACE refinement,
        geometricError and bounding spheres from the nodes (metres), the content the node's patches
        as a GLB; for a georeferenced site the root transform is east-north-up at the scene's
        sun.latitude/longitude. The first GET of tileset.json queues the export job; a tile is
        404 until tileset.json exists (the worker writes it last).
      security: [{}, {bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200":
          description: the file, immutable
          headers:
            ETag: {$ref: "#/components/headers/ETag"}
            Cache-Control: {$ref: "#/components/headers/CacheControl"}
          content:
            application/json:
              schema: {type: object}
            model/gltf-binary:
              schema: {$ref: "#/components/schemas/Binary"}
        "202": {$ref: "#/components/responses/ExportPending"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/prints/{pid}/files/{name}:
    parameters:
      - {$ref: "#/components/parameters/PrintId"}
      - name: name
        in: path
        required: true
        description: print.tif, preview.png, print.json or section-<i>.svg
        schema: {type: string}
    get:
      operationId: getPrintFile
      tags: [prints]
      summary: one file of a finished print (staff)
      security: [{bearer: []}]
      responses:
        "200":
          description: the file
          content:
            image/tiff:
              schema: {type: string, format: binary}
            image/png:
              schema: {type: string, format: binary}
            application/json:
              schema: {type: object}
            image/svg+xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/jobs/{job}:
    parameters:
      - name: job
        in: path
        required: true
        description: the job id
        schema: {type: integer, minimum: 1}
    get:
      operationId: getJob
      tags: [jobs]
      summary: job state, stage, progress and per-stage timings (staff)
      security: [{bearer: []}]
      responses:
        "200":
          description: the job
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
    delete:
      operationId: cancelJob
      tags: [jobs]
      summary: cancel a queued or running job (staff)
      security: [{bearer: []}]
      responses:
        "200":
          description: the cancelled job
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/tokens:
    get:
      operationId: listTokens
      tags: [admin]
      summary: every token, never a secret (admin)
      security: [{bearer: []}]
      responses:
        "200":
          description: the tokens, by id
          content:
            application/json:
              schema:
                type: array
                items: {$ref: "#/components/schemas/Token"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "500": {$ref: "#/components/responses/Internal"}
    post:
      operationId: createToken
      tags: [admin]
      summary: create a token; the secret is answered once and only its hash is stored (admin)
      security: [{bearer: []}]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [role, label]
              properties:
                role: {type: string, enum: [viewer, staff, admin]}
                label: {type: string, minLength: 1, maxLength: 200}
                expires: {type: integer, minimum: 1, description: "ms since the epoch, in the future; absent: never"}
      responses:
        "201":
          description: the token, with its secret (`token`), shown this once
          content:
            application/json:
              schema: {$ref: "#/components/schemas/TokenCreated"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/tokens/{tid}:
    parameters:
      - name: tid
        in: path
        required: true
        description: the token id
        schema: {type: integer, minimum: 1}
    delete:
      operationId: revokeToken
      tags: [admin]
      summary: revoke a token; its next request is 401 and its open WebSockets close within a second (admin)
      security: [{bearer: []}]
      responses:
        "204": {description: revoked (a second revocation keeps the first time)}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/audit:
    get:
      operationId: listAudit
      tags: [admin]
      summary: the audit log of every write, newest first (admin)
      security: [{bearer: []}]
      parameters:
        - name: limit
          in: query
          required: false
          description: at most this many rows (default 100)
          schema: {type: integer, minimum: 1, maximum: 1000}
        - name: before
          in: query
          required: false
          description: only rows with an id below this one (the last id of the previous page)
          schema: {type: integer, minimum: 1}
      responses:
        "200":
          description: audit rows, newest first
          content:
            application/json:
              schema:
                type: array
                items: {$ref: "#/components/schemas/AuditEntry"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/session:
    post:
      operationId: signIn
      tags: [admin]
      summary: sign in — exchange a token for a session cookie (the web pages)
      description: |
        Sets `patina_session` (HttpOnly; SameSite=Strict; Path=/) and `patina_csrf` (readable by
        the page, sent back as X-CSRF-Token on writes), both `Secure` when the request came over
        TLS (`--trust-proxy` and X-Forwarded-Proto https). The session lasts `--session-hours`
        (12) and never past its token's expiry; revoking the token ends it. Refused from another
        Origin (403).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              additionalProperties: false
              required: [token]
              properties:
                token: {type: string, minLength: 1, maxLength: 1024}
      responses:
        "204":
          description: signed in; the cookies are set
          headers:
            Set-Cookie:
              description: "patina_session=…; Path=/; SameSite=Strict; HttpOnly[; Secure] and patina_csrf=…; Path=/; SameSite=Strict[; Secure]"
              schema: {type: string}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "500": {$ref: "#/components/responses/Internal"}
    get:
      operationId: whoAmI
      tags: [admin]
      summary: who is signed in (by the session cookie or a bearer token)
      security: [{session: []}, {bearer: []}]
      responses:
        "200":
          description: the caller
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SessionInfo"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
    delete:
      operationId: signOut
      tags: [admin]
      summary: sign out — the session ends (its WebSockets close) and both cookies are cleared
      security: [{}, {session: []}, {bearer: []}]
      responses:
        "204": {description: "signed out (also when there was no session); Set-Cookie with Max-Age=0"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/uploads:
    options:
      operationId: tusDiscover
      tags: [uploads]
      summary: tus 1.0 discovery
      responses:
        "204":
          description: "the tus headers: Tus-Version, Tus-Extension (creation,termination) and Tus-Max-Size"
          headers:
            Tus-Resumable: {$ref: "#/components/headers/TusResumable"}
            Tus-Version:
              required: true
              schema: {type: string, enum: [1.0.0]}
            Tus-Extension:
              required: true
              schema: {type: string, example: "creation,termination"}
            Tus-Max-Size:
              required: true
              description: the upload limit in bytes
              schema: {type: integer}
        "401": {$ref: "#/components/responses/Unauthorized"}
    post:
      operationId: tusCreate
      tags: [uploads]
      summary: tus creation (staff)
      security: [{bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
        - name: Upload-Length
          in: header
          required: true
          description: the total size in bytes
          schema: {type: integer, minimum: 0}
        - name: Upload-Metadata
          in: header
          description: "comma-separated 'key base64(value)' pairs; filename is kept (format detection)"
          schema: {type: string}
      responses:
        "429": {$ref: "#/components/responses/TooManyRequests"}
        "201":
          description: created; Location is the upload's URL
          headers:
            Location: {$ref: "#/components/headers/Location"}
            Tus-Resumable: {$ref: "#/components/headers/TusResumable"}
            Upload-Offset: {$ref: "#/components/headers/UploadOffset"}
          content:
            application/json:
              schema:
                type: object
                required: [id, length, offset]
                properties:
                  id: {type: string, description: the upload id (32 hex characters)}
                  length: {type: integer}
                  offset: {type: integer, enum: [0]}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "412": {$ref: "#/components/responses/TusVersionMismatch"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/uploads/{upload}:
    parameters:
      - name: upload
        in: path
        required: true
        description: the upload id (32 hex characters)
        schema: {type: string}
    head:
      operationId: tusHead
      tags: [uploads]
      summary: tus offset (staff); Cache-Control no-store
      security: [{bearer: []}]
      responses:
        "200":
          description: the offsets, in headers
          headers:
            Tus-Resumable: {$ref: "#/components/headers/TusResumable"}
            Upload-Offset: {$ref: "#/components/headers/UploadOffset"}
            Upload-Length:
              required: true
              schema: {type: integer}
        "401": {description: "no token, or an unknown one (no body: HEAD)"}
        "403": {description: "not a staff token (no body: HEAD)"}
        "404": {description: "no such upload (no body: HEAD)"}
    patch:
      operationId: tusPatch
      tags: [uploads]
      summary: tus append (staff) at the stored offset
      security: [{bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
        - name: Upload-Offset
          in: header
          required: true
          description: the offset these bytes start at (the stored offset)
          schema: {type: integer, minimum: 0}
      requestBody:
        required: true
        content:
          application/offset+octet-stream:
            schema: {$ref: "#/components/schemas/Binary"}
      responses:
        "204":
          description: appended; the upload is complete once Upload-Offset reaches Upload-Length
          headers:
            Tus-Resumable: {$ref: "#/components/headers/TusResumable"}
            Upload-Offset: {$ref: "#/components/headers/UploadOffset"}
        "400":
          description: "a bad Upload-Offset, or bytes past Upload-Length (a body over the upload limit is always past it)"
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409":
          description: Upload-Offset differs from the stored offset (given in Upload-Offset), or the upload is complete
          headers:
            Tus-Resumable: {$ref: "#/components/headers/TusResumable"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
        "412": {$ref: "#/components/responses/TusVersionMismatch"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "507": {$ref: "#/components/responses/InsufficientStorage"}
        "500": {$ref: "#/components/responses/Internal"}
    delete:
      operationId: tusDelete
      tags: [uploads]
      summary: tus termination (staff) of a partial upload
      security: [{bearer: []}]
      parameters:
        - {$ref: "#/components/parameters/TusResumable"}
      responses:
        "204":
          description: removed
          headers:
            Tus-Resumable: {$ref: "#/components/headers/TusResumable"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
        "412": {$ref: "#/components/responses/TusVersionMismatch"}
        "500": {$ref: "#/components/responses/Internal"}
  /api/ws:
    get:
      operationId: openWebSocket
      tags: [service]
      summary: WebSocket (upgrade); job push and prioritised chunk requests
      description: |
        Authenticated by the upgrade's session cookie (the web pages; the Origin must be this
        server's, else 403) or Authorization header, or by a first message
        {"type":"auth","token":T} (API clients), answered {"type":"auth","role","label"}; a wrong
        token there, an auth message that is not the first, and a token in the URL (?token=, no
        longer accepted) close the socket with 1008 and the reason. A socket whose token is
        revoked or expires, or whose sign-in session ends, closes with 1008 within a second.
        Client text messages:
        {"type":"subscribe","job":N} (staff), {"type":"unsubscribe","job":N},
        {"type":"request","id":R,"url":"/api/models/1/versions/1/nodes/7","priority":P},
        {"type":"cancel","id":R}. Server: {"type":"job","job":Job} on every change;
        chunks as binary messages [u32 little-endian header length][header JSON
        {"type":"chunk","id","url","etag","bytes"}][chunk bytes]; failures as
        {"type":"error","id","status","message"}. Highest priority first; one message in flight.
      security: [{}, {session: []}, {bearer: []}]
      responses:
        "101": {description: switching protocols}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "426": {$ref: "#/components/responses/UpgradeRequired"}
  /:
    get:
      operationId: getWebClient
      tags: [service]
      summary: the web client (model list)
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200": {$ref: "#/components/responses/WebPage"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/WebClientMissing"}
  /view/{id}:
    parameters:
      - name: id
        in: path
        required: true
        description: the model to view (the page reads it; the server serves the same page for any id)
        schema: {type: string}
    get:
      operationId: getViewerPage
      tags: [service]
      summary: the web client (viewer of one model)
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200": {$ref: "#/components/responses/WebPage"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/WebClientMissing"}
  /upload:
    get:
      operationId: getUploadPage
      tags: [service]
      summary: the web client (upload page; index.html when the bundle has no upload.html)
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
      responses:
        "200": {$ref: "#/components/responses/WebPage"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/WebClientMissing"}
  /compare:
    get:
      operationId: getComparePage
      tags: [service]
      summary: "the web client (compare view of two models or versions; index.html when the bundle has no compare.html)"
      description: |
        The server serves the same page for any query; the page reads it (web-client/src/ui/ComparePage.js)
        and names a bad side on the page ("right: model 5 has no version 9").
      parameters:
        - {$ref: "#/components/parameters/IfNoneMatch"}
        - name: left
          in: query
          description: "the left side: a model id (the version it serves) or ID@version; default the layout's compare.left"
          schema: {type: string, pattern: "^[1-9][0-9]*(@[1-9][0-9]*)?$"}
        - name: right
          in: query
          description: the right side, as left
          schema: {type: string, pattern: "^[1-9][0-9]*(@[1-9][0-9]*)?$"}
        - name: layout
          in: query
          description: "a model id whose layout's compare pairing (Layout.compare: sides, mode, link) the page opens"
          schema: {type: integer, minimum: 1}
        - name: mode
          in: query
          description: two views side by side, or one canvas split by a slider
          schema: {type: string, enum: [sideBySide, swipe], default: sideBySide}
        - name: link
          in: query
          description: "the links on, comma-separated (absent: all): camera, light, time, display"
          schema: {type: string}
        - name: triangles
          in: query
          description: the triangle budget both models share
          schema: {type: number, default: 2000000}
      responses:
        "200": {$ref: "#/components/responses/WebPage"}
        "304": {$ref: "#/components/responses/NotModified"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/WebClientMissing"}
components:
  securitySchemes:
    session:
      type: apiKey
      in: cookie
      name: patina_session
      description: "the sign-in session cookie of POST /api/session; writes also need the X-CSRF-Token header"
    bearer:
      type: http
      scheme: bearer
      description: "a token from PATINA_ADMIN_TOKEN or `patina-server token create`; roles viewer < staff < admin"
  parameters:
    PrintId:
      name: pid
      in: path
      required: true
      description: the print id
      schema: {type: integer, minimum: 1}
    ModelId:
      name: id
      in: path
      required: true
      description: the model id
      schema: {type: integer, minimum: 1}
    VersionNumber:
      name: version
      in: path
      required: true
      description: the version number (1, 2, … per model)
      schema: {type: integer, minimum: 1}
    IfNoneMatch:
      name: If-None-Match
      in: header
      description: an ETag from an earlier answer; 304 when it still matches
      schema: {type: string}
    IfMatch:
      name: If-Match
      in: header
      description: "the ETag of the version being changed; without it 428, with a stale one 412"
      schema: {type: string}
    TusResumable:
      name: Tus-Resumable
      in: header
      required: true
      description: the tus protocol version (412 without it)
      schema: {type: string, enum: [1.0.0]}
  headers:
    ETag:
      description: a strong entity tag
      required: true
      schema: {type: string}
    CacheControl:
      description: "public, max-age=31536000, immutable (published versions never change)"
      required: true
      schema: {type: string}
    Location:
      description: the URL of the created resource
      required: true
      schema: {type: string}
    TusResumable:
      description: the tus protocol version
      required: true
      schema: {type: string, enum: [1.0.0]}
    UploadOffset:
      description: the bytes stored so far
      required: true
      schema: {type: integer, minimum: 0}
  responses:
    TooManyRequests:
      description: the rate limit of a heavy route (uploads, bakes, prints), per token and per client address, is reached
      headers:
        Retry-After:
          description: whole seconds until the request is served again
          schema: {type: integer, minimum: 1}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    ExportPending:
      description: "the export job that writes the file is queued or running: ask again (Retry-After)"
      headers:
        Retry-After:
          description: whole seconds to wait before asking again
          schema: {type: integer, minimum: 1}
      content:
        application/json:
          schema:
            type: object
            required: [job, state, progress, export]
            properties:
              job: {type: integer, description: "the export job (GET /api/jobs/{job}, staff)"}
              state: {type: string, enum: [queued, running]}
              progress: {type: number, minimum: 0, maximum: 1}
              export: {type: string, enum: [glb, 3dtiles]}
    BadRequest:
      description: invalid request (the message names the field or header and why)
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Unauthorized:
      description: no token where one is needed, or an unknown or malformed one
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Forbidden:
      description: the token's role is too low (this route needs staff)
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NotFound:
      description: no such model, version, node, hot spot, layout, job, photo or upload
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Conflict:
      description: "the resource is not in a state that allows this (no mesh yet, not complete, already finished)"
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    PreconditionFailed:
      description: "the resource changed since that ETag (someone else edited it)"
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    PreconditionRequired:
      description: If-Match is required and was not given
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    TusVersionMismatch:
      description: no Tus-Resumable 1.0.0
      headers:
        Tus-Version:
          required: true
          schema: {type: string, enum: [1.0.0]}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    InsufficientStorage:
      description: "the disk is full (code insufficient_storage; the message names the file and ENOSPC): nothing was recorded, a tus upload keeps the offset it had stored; the same request may succeed once there is room"
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    PayloadTooLarge:
      description: the body (or Upload-Length) is over the server's limit
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    UnsupportedMediaType:
      description: "the body has the wrong Content-Type, or (code unsupported) a scene version this build does not read"
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    UpgradeRequired:
      description: not a WebSocket upgrade request
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Internal:
      description: an unexpected failure (logged); the server keeps serving
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NotModified:
      description: If-None-Match matched; no body
      headers:
        ETag: {$ref: "#/components/headers/ETag"}
    WebPage:
      description: the web client's page
      headers:
        ETag: {$ref: "#/components/headers/ETag"}
      content:
        text/html:
          schema: {type: string}
    WebClientMissing:
      description: the web client is not installed (no --web bundle)
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
  schemas:
    Token:
      type: object
      required: [id, label, role, created, lastUsed, expires, revoked]
      properties:
        id: {type: integer}
        label: {type: string}
        role: {type: string, enum: [viewer, staff, admin]}
        created: {type: integer, description: ms since the epoch}
        lastUsed: {type: integer, nullable: true, description: "ms since the epoch, recorded at most once a minute"}
        expires: {type: integer, nullable: true, description: "ms since the epoch; null: never"}
        revoked: {type: integer, nullable: true, description: "ms since the epoch; null: not revoked"}
    TokenCreated:
      allOf:
        - {$ref: "#/components/schemas/Token"}
        - type: object
          required: [token]
          properties:
            token: {type: string, description: "the secret, shown this once"}
    AuditEntry:
      type: object
      required: [id, at, token, tokenId, method, route, target, status, client]
      properties:
        id: {type: integer}
        at: {type: integer, description: ms since the epoch}
        token: {type: string, description: "the token's label, or \"anonymous\""}
        tokenId: {type: integer, nullable: true}
        method: {type: string, example: POST}
        route: {type: string, example: "/api/models/{id}/bake"}
        target: {type: string, description: "the route's path parameters joined by '/', e.g. \"7\""}
        status: {type: integer, description: the status answered}
        client: {type: string, description: "the client's address (X-Forwarded-For's last with --trust-proxy); \"\" for rows before it was kept"}
    SessionInfo:
      type: object
      required: [id, label, role, expires, tokenExpires, via]
      properties:
        id: {type: integer, description: the token's id}
        label: {type: string}
        role: {type: string, enum: [viewer, staff, admin]}
        expires: {type: integer, nullable: true, description: "ms since the epoch: when the session ends (by cookie) or the token expires (bearer; null: never)"}
        tokenExpires: {type: integer, nullable: true, description: "ms since the epoch; null: never"}
        via: {type: string, enum: [cookie, bearer]}
    Binary:
      type: string
      format: binary
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code: {type: string, example: invalid_argument, description: "the error's class (invalid_argument, unauthorized, forbidden, not_found, failed_precondition, unsupported, resource_exhausted, internal, …)"}
            message: {type: string}
    Scene:
      type: object
      description: |
        The scene (DESIGN.md "Scene"): what the object is and which effects to bake. The server
        validates every member (400 naming the field) and stores the canonical form; an effect
        that is absent is not baked. Without `effects`, the kind's preset is used.
      additionalProperties: false
      properties:
        version: {type: integer, description: "1 (another version: 415)"}
        kind: {type: string, enum: [object, site, print], default: object}
        units: {type: string, enum: [mm, cm, m, km, in, ft], default: mm}
        up:
          description: >-
            The model's up direction in its own frame: an axis name or a non-zero vector (kept as
            given). Absent: the input format's convention (+z for STL, +y otherwise); the bake
            writes the one it used into the index as `up: {vector, source}`.
          oneOf:
            - {type: string, enum: ["+x", "-x", "+y", "-y", "+z", "-z"]}
            - {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        effects:
          type: object
          additionalProperties: false
          properties:
            color: {type: object, description: "masks, the staff adjustments of each photo (images), and the accuracy knobs blend, outlierDeltaE, harmonize, depthNormalization, flagDeltaE (protocol/README.md)"}
            ambientOcclusion: {type: object, description: "rays, maxDistance, obscurance, bounces"}
            shOcclusion: {type: object, description: "order, rays, bounces"}
            sun: {type: object, description: "latitude, longitude, date, timeZone, steps, northAzimuthDeg, startTime, endTime"}
            sky: {type: object, description: "probes or an analytic model"}
            deviation:
              type: object
              description: >-
                The deviation map: reference {model, version?}, maxDistance (model units), align
                (none|icp). Queueing its bake answers 400 when the reference model or version does
                not exist, 404 when the token may not read it (protocol/README.md "deviation").
    StoredFile:
      type: object
      required: [id, sha256, size]
      properties:
        id: {type: string, description: "the upload's id (32 hex characters)"}
        sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
        size: {type: integer, minimum: 0}
    SkyProbe:
      type: object
      required: [name, time, sha256]
      properties:
        name: {type: string, description: "the probe's file name, e.g. 0630.exr"}
        time: {type: string, pattern: "^[0-9]{2}:[0-9]{2}$", description: "local time of the capture (sun.timeZone)"}
        sha256: {type: string, pattern: "^[0-9a-f]{64}$"}
    StoredUpload:
      type: object
      required: [upload]
      properties:
        upload: {$ref: "#/components/schemas/StoredFile"}
        registration: {$ref: "#/components/schemas/Registration"}
    StoredRegistration:
      type: object
      required: [upload, registration]
      properties:
        upload: {$ref: "#/components/schemas/StoredFile"}
        registration: {$ref: "#/components/schemas/Registration"}
    Registration:
      type: object
      description: a camera registration as parsed at upload
      required: [format, cameras, photos]
      properties:
        format: {type: string, enum: [patina, colmap, bundler]}
        cameras: {type: integer, minimum: 0}
        photos:
          type: object
          required: [present, missing, extra]
          properties:
            present: {type: array, items: {type: string}, description: "photos the cameras name that the model has"}
            missing: {type: array, items: {type: string}, description: "photos the cameras name that the model lacks"}
            extra: {type: array, items: {type: string}, description: "photos the model has that no camera names (the colour bake fails on them)"}
    Model:
      type: object
      required: [id, name, public, state, job, version, index, scene, attributes, stats]
      properties:
        id: {type: integer}
        name: {type: string}
        public: {type: boolean}
        visibility: {type: string, enum: [public, private], description: "the same as public, as PATCH names it"}
        thumbnail: {type: string, nullable: true, description: "URL of the current version's thumbnail (immutable), null when it has none"}
        state: {type: string, enum: [empty, queued, running, ready, failed]}
        version: {type: integer, nullable: true, description: the current version number}
        job: {type: integer, nullable: true, description: the latest job}
        scene: {$ref: "#/components/schemas/Scene"}
        attributes: {type: array, items: {$ref: "#/components/schemas/Attribute"}}
        stats:
          type: object
          description: empty until a version is published
          properties:
            nodes: {type: integer}
            bytes: {type: integer}
            triangles: {type: integer}
        index: {type: string, nullable: true, description: "URL of the current version's index"}
    Vector3:
      type: array
      items: {type: number}
      minItems: 3
      maxItems: 3
    PrintRequest:
      type: object
      additionalProperties: false
      required: [view, mmPerPixel, style]
      properties:
        version: {type: integer, minimum: 1, description: "a published version number; absent: the current one"}
        view:
          oneOf:
            - {type: string, enum: [front, back, left, right, top, bottom]}
            - type: object
              additionalProperties: false
              required: [direction, up]
              properties:
                direction: {$ref: "#/components/schemas/Vector3"}
                up: {$ref: "#/components/schemas/Vector3"}
        center: {$ref: "#/components/schemas/Vector3"}
        extent:
          type: array
          description: width and height of the window in model units (default the silhouette + 2 %)
          items: {type: number}
          minItems: 2
          maxItems: 2
        mmPerPixel: {type: number, description: millimetres of the object per pixel}
        style: {type: string, enum: [ao, color, color+ao, lambert, depth, normal]}
        sections:
          type: array
          maxItems: 4
          items:
            type: object
            additionalProperties: false
            required: [point, normal]
            properties:
              point: {$ref: "#/components/schemas/Vector3"}
              normal: {$ref: "#/components/schemas/Vector3"}
        samples: {type: integer, enum: [1, 4, 16]}
        scaleBar: {type: boolean}
        cutFace: {type: string, enum: [tint, hatch], default: tint, description: "a section's cut face: flat tint, or tint with 45° hatching"}
        compression: {type: string, pattern: "^(zip|zip:[1-9]|none)$", default: zip, description: "the TIFF's compression: deflate at a level (zip = zip:3) or none; the pixels are the same at every level"}
    Print:
      type: object
      required: [id, model, version, state, job, request, files]
      properties:
        id: {type: integer}
        model: {type: integer}
        version: {type: integer, description: the version number printed}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        job: {type: integer}
        progress: {type: number, minimum: 0, maximum: 1}
        error: {type: string}
        request: {type: object, description: "the request, canonical"}
        files:
          type: object
          required: [tiff, preview, json, sections]
          properties:
            tiff: {type: string, nullable: true, description: "its URL once done"}
            preview: {type: string, nullable: true}
            json: {type: string, nullable: true}
            sections:
              type: array
              items: {type: string}
    Job:
      type: object
      required: [id, model, state, stage, progress, error, attempts, maxAttempts, stages, version]
      properties:
        id: {type: integer}
        model: {type: integer}
        state: {type: string, enum: [queued, running, done, failed, cancelled]}
        stage: {type: string, description: the current stage (empty before the first)}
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
        version: {type: integer, nullable: true, description: the catalog id of the version it published}
        created: {type: integer, description: ms since the epoch}
        updated: {type: integer, description: ms since the epoch}
    VersionEntry:
      type: object
      required: [version, created, scene, job, current, stats, state, index]
      properties:
        version: {type: integer, minimum: 1, description: "the version number"}
        created: {type: integer, description: ms since the epoch}
        scene: {type: object, nullable: true, description: "the scene it was baked from (its job's inputs)"}
        job: {type: integer, description: the job that baked it}
        current: {type: boolean, description: "whether the model serves this version"}
        state: {type: string, enum: [published, retired]}
        index: {type: string, description: "URL of its index (immutable)"}
        stats:
          type: object
          properties:
            nodes: {type: integer}
            bytes: {type: integer}
            triangles: {type: integer}
            bakeSeconds: {type: number, nullable: true, description: "the sum of its job's stage times"}
    Attribute:
      type: object
      required: [name, dracoId, type, components]
      properties:
        name: {type: string, example: position}
        dracoId: {type: integer}
        type: {type: string, example: float32}
        components: {type: integer}
    Index:
      type: object
      required: [version, units, bounds, attributes, nodes]
      properties:
        version: {type: integer}
        format: {type: string, enum: [patina-model/1, patina-model/2]}
        pack:
          type: string
          description: "patina-model/2: the chunk pack's URL relative to the index (chunks.pack); node i is bytes offset..offset+bytes-1 of it"
        units: {type: string}
        origin: {type: array, items: {type: number}}
        bounds:
          type: object
          properties:
            min: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            max: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        grid: {type: object}
        attributes: {type: array, items: {$ref: "#/components/schemas/Attribute"}}
        roots: {type: array, items: {type: integer}}
        triangles: {type: integer}
        nodes:
          type: array
          items:
            type: object
            required: [id, error, sphere, triangles, vertices, bytes, url, children, patches]
            properties:
              id: {type: integer}
              level: {type: integer}
              error: {type: number}
              sphere: {type: array, items: {type: number}, minItems: 4, maxItems: 4, description: "x, y, z, r"}
              triangles: {type: integer}
              vertices: {type: integer, maximum: 65535}
              bytes: {type: integer}
              offset: {type: integer, description: "patina-model/2: the chunk's first byte in the pack"}
              url: {type: string, description: the chunk's URL relative to the index}
              children: {type: array, items: {type: integer}}
              patches:
                type: array
                items:
                  type: object
                  required: [child, triangles, offset, size]
                  properties:
                    child: {type: integer, nullable: true, description: null for the sink}
                    triangles: {type: integer}
                    offset: {type: integer}
                    size: {type: integer}
    HotspotInput:
      type: object
      additionalProperties: false
      required: [position, title]
      description: "a hot spot as sent (id, revision and updated are accepted and ignored)"
      properties:
        position: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: "finite, model units"}
        normal: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: "non-zero, stored normalised"}
        title: {type: string, minLength: 1, maxLength: 200}
        body: {type: string, description: "plain text or Markdown; HTML tags are removed; at most 20000 bytes"}
        kind: {type: string, enum: [text, image, link, model], default: text}
        target: {type: string, nullable: true, description: "http(s) URL for image/link, a model id for model, none for text"}
        ordinal: {type: integer, minimum: -1000000, maximum: 1000000, description: display order}
        id: {type: integer}
        revision: {type: integer}
        updated: {type: integer}
    Hotspot:
      type: object
      required: [id, position, normal, title, body, kind, target, ordinal, revision, updated]
      properties:
        id: {type: integer}
        position: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        normal: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
        title: {type: string}
        body: {type: string}
        kind: {type: string, enum: [text, image, link, model]}
        target: {type: string, nullable: true}
        ordinal: {type: integer}
        revision: {type: integer}
        updated: {type: integer, description: ms since the epoch}
    Layout:
      type: object
      additionalProperties: false
      description: "how the viewer shows the model (protocol/layout.h); every member optional, absent ones keep the viewer's default"
      properties:
        version: {type: integer, enum: [1], description: "always written back"}
        title: {type: string, maxLength: 200}
        credit: {type: string, maxLength: 2000, description: credit line shown with the title}
        background: {type: string, pattern: "^#[0-9a-fA-F]{6}$"}
        controls:
          type: object
          additionalProperties: false
          description: which of the viewer's controls show (absent ones show)
          properties:
            miniView: {type: boolean}
            light: {type: boolean}
            stats: {type: boolean}
            displayMenu: {type: boolean}
            timeSlider: {type: boolean}
            tools: {type: boolean}
            hotspotList: {type: boolean}
        camera:
          type: object
          additionalProperties: false
          required: [target, distance, orientation]
          description: "the initial view: looks at target from distance along what orientation turns +z into"
          properties:
            target: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
            distance: {type: number, minimum: 0, exclusiveMinimum: true}
            orientation: {type: array, items: {type: number}, minItems: 4, maxItems: 4, description: "unit quaternion x, y, z, w"}
            fov: {type: number, minimum: 1, maximum: 179, description: "vertical, degrees"}
        light:
          type: object
          additionalProperties: false
          required: [direction]
          properties:
            direction: {type: array, items: {type: number}, minItems: 3, maxItems: 3, description: "view space, not zero; stored normalised"}
            exposure: {type: number, minimum: 0.05, maximum: 20}
        compare:
          type: object
          additionalProperties: false
          required: [left, right]
          description: a compare pairing the viewer opens (as /compare?left=ID@v&right=ID@v)
          properties:
            left: {$ref: "#/components/schemas/CompareSide"}
            right: {$ref: "#/components/schemas/CompareSide"}
            mode: {type: string, enum: [sideBySide, swipe], default: sideBySide}
            link:
              type: object
              additionalProperties: false
              description: what moves together between the sides (absent ones are linked)
              properties:
                camera: {type: boolean}
                light: {type: boolean}
                section: {type: boolean}
                time: {type: boolean}
                display: {type: boolean}
        kiosk:
          type: object
          additionalProperties: false
          required: [enabled]
          description: no chrome; after idleResetSeconds without input the viewer returns to the initial view
          properties:
            enabled: {type: boolean}
            idleResetSeconds: {type: integer, minimum: 5, maximum: 86400}
        panels:
          type: array
          maxItems: 64
          items:
            type: object
            additionalProperties: false
            required: [id, kind]
            properties:
              id: {type: string, description: "letters, digits, '.', '-', '_'; unique"}
              kind: {type: string, enum: [viewer, text, image, hotspots, models]}
              title: {type: string}
              model: {type: integer, minimum: 1}
              text: {type: string}
              src: {type: string, description: an http(s) URL}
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
            additionalProperties: false
            required: [label, action]
            properties:
              label: {type: string, minLength: 1, maxLength: 200}
              action: {type: string, enum: [resetView, toggleHotspots, toggleLight, toggleAttribute, link]}
              target: {type: string, description: "an http(s) URL for link"}
              panel: {type: string, description: the id of a panel of the layout}
    CompareSide:
      type: object
      additionalProperties: false
      required: [model]
      properties:
        model: {type: integer, minimum: 1}
        version: {type: integer, minimum: 1, description: "absent: the current version"}
    ColorReport:
      type: object
      required: [model, version, state, job, adjustments, report, images]
      properties:
        model: {type: integer}
        version: {type: integer, nullable: true}
        state: {type: string, enum: [empty, queued, running, ready, failed]}
        job: {type: integer, nullable: true, description: the latest job}
        adjustments: {type: object, description: "effects.color.images of the current scene, by photo name"}
        report: {type: object, nullable: true, description: "bakeColor metrics (points, coveredPoints, seconds*, blend, harmonize, depthNormalization, harmonization, warnings) without images"}
        images:
          type: array
          items:
            type: object
            properties:
              photo: {type: string, description: the photo name (the key of effects.color.images)}
              image: {type: string, description: "the camera's image name"}
              points: {type: integer, description: vertices this photo contributes to}
              meanWeight: {type: number}
              minWeight: {type: number}
              maxWeight: {type: number}
              weight: {type: number, enum: [1, 0.5, 0.25], description: the weight staff set}
              weightScale: {type: number, description: "the weight factor applied (camera file x staff; 0 when excluded)"}
              excluded: {type: boolean}
              adjusted: {type: boolean, description: the scene has an entry for this photo}
              coherenceDeltaE: {type: number, description: weighted mean ΔE*ab of its samples against the blend}
              harmonisedCoherenceDeltaE: {type: number, description: "the same after its harmonisation gain (flagged above effects.color.flagDeltaE)"}
              flagged: {type: boolean}
              reasons: {type: array, items: {type: string}, description: "why it is flagged, one sentence each (empty when not)"}
              gain: {type: array, items: {type: number}, description: "the harmonisation gain applied to its samples, per linear RGB channel"}
              outlierFraction: {type: number, description: "share of its sample weight the robust blend set aside"}
              depthReference: {type: number, description: "z_ref of its depth mask, model units"}
              betterCamera:
                type: object
                description: "present when its colours agree far better with another camera's pose (a misassigned photo)"
                properties:
                  camera: {type: string, description: "that camera's image name"}
                  coherenceDeltaE: {type: number}
                  ownCoherenceDeltaE: {type: number}
              appliedCorrection: {type: array, nullable: true, items: {type: array, items: {type: number}}, description: 4x4 XYZ matrix applied to its pixels}
              correction:
                type: object
                description: "the correction proposed for a flagged photo (never applied unless staff apply it)"
                properties:
                  status: {type: string, enum: [proposed, regularised, refused]}
                  space: {type: string, enum: [XYZ]}
                  matrix: {type: array, items: {type: array, items: {type: number}}}
                  conditionNumber: {type: number, nullable: true}
                  ridge: {type: number}
                  reason: {type: string}
