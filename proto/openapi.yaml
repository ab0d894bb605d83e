openapi: 3.1.0
info:
  title: medmeshd
  version: 0.1.0
  summary: Smooth, accurate meshes from stair-stepped Marching Cubes surfaces of segmentation masks.
  description: |
    medmeshd runs medmesh's learned cascade (staircase detection, staircase-sensitive Laplacian,
    uFND descriptors, per-cluster RBF normal regression, vertex update) on an uploaded mesh or
    mask volume and returns the optimised mesh.

    **Uploads.** Send the file either raw, with its own `Content-Type` (table below), or as the
    multipart field `file`. `application/octet-stream` (and a multipart part without a useful type)
    is sniffed from the bytes; a declared type whose bytes are another format is refused with 415.
    Bodies need a `Content-Length`: chunked uploads (411), `Content-Encoding` (415) and
    `application/x-www-form-urlencoded` (415, curl's default for `--data-binary`) are refused
    before the body is read, as is a `Content-Length` over the limit (413).

    **Connections.** On any path, before a request is routed: the request line and headers must
    arrive within `--header-timeout-s` (408) and fit in `--max-header-kb` (431); one client address
    may hold `--max-connections-per-client` connections (429 with `Retry-After`), and at most
    `--max-waiting-connections` may be sending headers at once (503). These answers are
    `application/problem+json` without `instance`.

    | format | media types |
    |---|---|
    | Draco | `application/x-draco`, `model/x-draco` |
    | PLY (ascii, binary) | `application/x-ply`, `application/ply`, `model/x-ply` |
    | OBJ | `model/obj`, `application/x-tgif` |
    | STL (ascii, binary) | `model/stl`, `application/sla`, `model/x.stl-binary`, `model/x.stl-ascii` |
    | NIfTI-1/-2 `.nii` | `application/x-nifti`, `application/nifti` |
    | NIfTI `.nii.gz` | `application/gzip`, `application/x-gzip` |
    | NRRD `.nrrd`, `.seg.nrrd` | `application/x-nrrd` |
    | DICOM Segmentation `.dcm` (BINARY, FRACTIONAL) | `application/dicom` |
    | any of the above | `application/octet-stream` (sniffed) |

    **Masks.** Voxels with a non-zero label are inside. Without `label` every non-zero voxel forms
    one surface; `label=N` takes one label (422 when absent); `labels=all` makes one surface per
    label and returns them in **one Draco mesh** whose extra per-vertex generic attribute (int32,
    attribute metadata `name: label`) holds each vertex's label; `X-Medmesh-Labels` lists the
    labels in the order their vertices appear.
    A DICOM SEG's labels are its Segment Numbers, and every segment is its own surface by default
    (as with `labels=all`; overlapping segments stay separate surfaces); in formats other than Draco
    the surfaces share one file without labels, so `labels=all` is accepted with any `format` for
    a SEG. SEG results are in DICOM's LPS unless `frame=ras`.

    **Provenance** travels in response headers: `X-Medmesh-Pipeline` (which path ran:
    `slice-aware` or `cascade`), `X-Medmesh-Slice-Prior` (whether the model's learned slice prior
    corrected the interpolation between the kept slices), `X-Medmesh-Mesh-Grid` (mesh uploads: whether the Marching Cubes
    grid and mask were recovered, which gives the mesh the slice-aware path), `X-Medmesh-Model`, `X-Medmesh-Model-Checksum`,
    `X-Medmesh-Version`, `X-Medmesh-Frame`, `X-Medmesh-Faces`, `X-Medmesh-Vertices`,
    `X-Medmesh-Volume-Before`, `X-Medmesh-Volume-After` (mm³), `X-Medmesh-Slice-Direction`,
    `X-Medmesh-Slice-Direction-Estimated`, `Server-Timing` (decode, clean, surface, detect, cascade,
    decimate, encode, work; milliseconds) and `X-Request-Id` (echoed when the client sends a valid
    one, `[A-Za-z0-9._-]{1,64}`).

    **Errors** are `application/problem+json` (RFC 9457).
  license:
    name: Proprietary
    identifier: LicenseRef-medmesh
servers:
  - url: http://127.0.0.1:8080
security:
  - {}
  - bearer: []
tags:
  - name: optimize
    description: Synchronous and asynchronous optimisation.
  - name: models
    description: The loaded models.
  - name: operations
    description: Health, readiness, metrics and this document.
  - name: viewer
    description: |
      The web viewer page and the files it loads, served by medmeshd itself (nothing from the
      internet). Not protected by the token: the page asks for it and sends it on /v1/* calls.
paths:
  /v1/optimize:
    post:
      operationId: optimize
      tags: [optimize]
      summary: Optimise a mesh or mask volume and wait for the result.
      description: |
        Runs on the worker pool. Answers 503 with `Retry-After` when the queue is full and 504 when
        the request's deadline (`--deadline-s`, counted from its arrival) passes; its work is then
        cancelled at the next stage boundary.
      parameters:
        - $ref: '#/components/parameters/model'
        - $ref: '#/components/parameters/pipeline'
        - $ref: '#/components/parameters/stages'
        - $ref: '#/components/parameters/label'
        - $ref: '#/components/parameters/labels'
        - $ref: '#/components/parameters/slice_direction'
        - $ref: '#/components/parameters/format'
        - $ref: '#/components/parameters/quantization'
        - $ref: '#/components/parameters/frame'
        - $ref: '#/components/parameters/decimate'
        - $ref: '#/components/parameters/decimate_error'
      requestBody:
        $ref: '#/components/requestBodies/Input'
      responses:
        '200':
          $ref: '#/components/responses/Mesh'
        '400':
          $ref: '#/components/responses/Problem'
        '401':
          $ref: '#/components/responses/Problem'
        '408':
          $ref: '#/components/responses/Problem'
        '411':
          $ref: '#/components/responses/Problem'
        '413':
          $ref: '#/components/responses/Problem'
        '415':
          $ref: '#/components/responses/Problem'
        '422':
          $ref: '#/components/responses/Problem'
        '429':
          $ref: '#/components/responses/Unavailable'
        '500':
          $ref: '#/components/responses/Problem'
        '503':
          $ref: '#/components/responses/Unavailable'
        '504':
          $ref: '#/components/responses/Problem'
  /v1/jobs:
    post:
      operationId: createJob
      tags: [optimize]
      summary: Queue an optimisation job.
      description: Same body and query as `POST /v1/optimize`; validation errors answer at once.
      parameters:
        - $ref: '#/components/parameters/model'
        - $ref: '#/components/parameters/pipeline'
        - $ref: '#/components/parameters/stages'
        - $ref: '#/components/parameters/label'
        - $ref: '#/components/parameters/labels'
        - $ref: '#/components/parameters/slice_direction'
        - $ref: '#/components/parameters/format'
        - $ref: '#/components/parameters/quantization'
        - $ref: '#/components/parameters/frame'
        - $ref: '#/components/parameters/decimate'
        - $ref: '#/components/parameters/decimate_error'
        - name: Idempotency-Key
          in: header
          required: false
          description: >-
            Any 1 to 255 visible ASCII characters (a UUID, for example). A retry with the same key
            and the same upload and parameters, while the first job lives, answers that job again
            (with `Idempotent-Replayed: true`) instead of queuing a second one. The same key with
            another upload or other parameters is 422; while its first request is still being
            submitted, 409 with Retry-After.
          schema:
            type: string
            minLength: 1
            maxLength: 255
      requestBody:
        $ref: '#/components/requestBodies/Input'
      responses:
        '202':
          description: Queued, or the job an earlier request with the same Idempotency-Key queued.
          headers:
            Location:
              description: The job's URL.
              schema:
                type: string
            Idempotent-Replayed:
              description: "`true` when the job is the one an earlier request with this Idempotency-Key created."
              schema:
                type: string
                enum: ['true']
            X-Request-Id:
              $ref: '#/components/headers/X-Request-Id'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '400':
          $ref: '#/components/responses/Problem'
        '401':
          $ref: '#/components/responses/Problem'
        '408':
          $ref: '#/components/responses/Problem'
        '411':
          $ref: '#/components/responses/Problem'
        '413':
          $ref: '#/components/responses/Problem'
        '409':
          $ref: '#/components/responses/Problem'
        '415':
          $ref: '#/components/responses/Problem'
        '422':
          $ref: '#/components/responses/Problem'
        '429':
          $ref: '#/components/responses/Unavailable'
        '503':
          $ref: '#/components/responses/Unavailable'
  /v1/jobs/{id}:
    parameters:
      - $ref: '#/components/parameters/jobId'
    get:
      operationId: getJob
      tags: [optimize]
      summary: A job's state, progress, stats and error.
      responses:
        '200':
          description: The job.
          headers:
            X-Request-Id:
              $ref: '#/components/headers/X-Request-Id'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '401':
          $ref: '#/components/responses/Problem'
        '404':
          $ref: '#/components/responses/Problem'
        '503':
          $ref: '#/components/responses/Unavailable'
    delete:
      operationId: deleteJob
      tags: [optimize]
      summary: Cancel a queued or running job, or forget a finished one.
      description: |
        A queued job is cancelled before it starts; a running one stops at its next stage boundary
        (202, then its state becomes `cancelled`). A finished job is removed with its result (204).
      responses:
        '202':
          description: Cancellation requested.
          headers:
            X-Request-Id:
              $ref: '#/components/headers/X-Request-Id'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '204':
          description: The finished job and its result were removed.
        '401':
          $ref: '#/components/responses/Problem'
        '404':
          $ref: '#/components/responses/Problem'
        '503':
          $ref: '#/components/responses/Unavailable'
  /v1/jobs/{id}/result:
    parameters:
      - $ref: '#/components/parameters/jobId'
    get:
      operationId: getJobResult
      tags: [optimize]
      summary: The mesh of a succeeded job.
      description: A failed or cancelled job answers with its problem; an unfinished one with 409.
      responses:
        '200':
          $ref: '#/components/responses/Mesh'
        '400':
          $ref: '#/components/responses/Problem'
        '401':
          $ref: '#/components/responses/Problem'
        '404':
          $ref: '#/components/responses/Problem'
        '409':
          $ref: '#/components/responses/Problem'
        '413':
          $ref: '#/components/responses/Problem'
        '415':
          $ref: '#/components/responses/Problem'
        '422':
          $ref: '#/components/responses/Problem'
        '410':
          $ref: '#/components/responses/Problem'
        '500':
          $ref: '#/components/responses/Problem'
        '503':
          $ref: '#/components/responses/Unavailable'
        '504':
          $ref: '#/components/responses/Problem'
  /v1/models:
    get:
      operationId: listModels
      tags: [models]
      summary: Loaded models with their cards, the default model and request defaults.
      responses:
        '200':
          description: The models.
          headers:
            X-Request-Id:
              $ref: '#/components/headers/X-Request-Id'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ModelList'
        '401':
          $ref: '#/components/responses/Problem'
  /healthz:
    get:
      operationId: healthz
      tags: [operations]
      summary: Liveness.
      security:
        - {}
      responses:
        '200':
          description: The process is alive.
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status:
                    const: ok
  /readyz:
    get:
      operationId: readyz
      tags: [operations]
      summary: Readiness (models loaded, queue not full, not shutting down).
      security:
        - {}
      responses:
        '200':
          description: Ready.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
        '503':
          description: Not ready.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Readiness'
  /metrics:
    get:
      operationId: metrics
      tags: [operations]
      summary: Prometheus text exposition 0.0.4.
      description: |
        Series: `medmesh_requests_total{route,method,code}`, `medmesh_request_duration_seconds{route}`
        (histogram), `medmesh_request_bytes_total`, `medmesh_response_bytes_total`,
        `medmesh_stage_duration_seconds{stage}` (histogram), `medmesh_jobs_total{state}`,
        `medmesh_job_duration_seconds{state}` (histogram),
        `medmesh_rejected_total{reason}`, `medmesh_queue_depth`, `medmesh_queue_capacity`,
        `medmesh_workers_busy`, `medmesh_workers`, `medmesh_threads_per_job`,
        `medmesh_jobs_stored`, `medmesh_models_loaded`, `medmesh_draining`, `medmesh_heap_in_use_bytes`,
        `process_resident_memory_bytes`.
      security:
        - {}
      responses:
        '200':
          description: The metrics.
          content:
            text/plain:
              schema:
                type: string
  /openapi.yaml:
    get:
      operationId: openapi
      tags: [operations]
      summary: This document.
      security:
        - {}
      responses:
        '200':
          description: OpenAPI 3.1 YAML.
          content:
            application/yaml:
              schema:
                type: string
  /:
    get:
      operationId: viewerPage
      tags: [viewer]
      summary: The web viewer (web/index.html).
      description: |
        Served with `Content-Security-Policy: default-src 'self'; script-src 'self'
        'wasm-unsafe-eval' 'sha256-<hash of the inline import map>'; worker-src blob:; connect-src
        'self' <--web-api-origin …>; img-src 'self' blob: data:; style-src 'self'; object-src 'none';
        base-uri 'none'; form-action 'none'; frame-ancestors 'none'` (three.js's Draco decoder compiles
        WebAssembly in a Blob-URL worker). `?api=<origin>` makes the page call another medmeshd, which
        must list the page's origin in `--cors-origin` and be listed in this server's `--web-api-origin`.
      security:
        - {}
      responses:
        '200':
          description: The page.
          headers:
            Content-Security-Policy:
              schema:
                type: string
            ETag:
              schema:
                type: string
          content:
            text/html:
              schema:
                type: string
        '304':
          description: Unchanged (`If-None-Match` matched the ETag).
        '503':
          description: |
            The viewer is not installed: no web root (`--web-root`, `MEDMESHD_WEB_ROOT`, else
            `share/medmesh/web` or the source tree's `web/` beside the executable), or three.js missing
            from its `node_modules` (`npm ci --prefix web`). The detail says which.
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /web/{file}:
    get:
      operationId: viewerFile
      tags: [viewer]
      summary: The page's own files (app.js, style.css) from the web root.
      security:
        - {}
      parameters:
        - name: file
          in: path
          required: true
          schema:
            type: string
            pattern: '^[A-Za-z0-9_-][A-Za-z0-9._-]*$'
      responses:
        '200':
          description: |
            The file, with its type from an allow-list of extensions (`.html`, `.js`, `.mjs`, `.css`,
            `.wasm` as `application/wasm`, `.json`), an `ETag` and `Cache-Control: no-cache`.
          content:
            text/javascript:
              schema:
                type: string
            text/css:
              schema:
                type: string
        '304':
          description: Unchanged.
        '404':
          $ref: '#/components/responses/Problem'
  /vendor/three/{path}:
    get:
      operationId: viewerThree
      tags: [viewer]
      summary: three.js from the web root's node_modules/three (build/ and examples/jsm/ only).
      description: |
        `path` spans up to six segments (e.g. `examples/jsm/libs/draco/draco_decoder.wasm`). Paths are
        resolved, symbolic links included, and must stay inside node_modules/three; dot segments,
        other folders and other extensions answer 404.
      security:
        - {}
      parameters:
        - name: path
          in: path
          required: true
          schema:
            type: string
      responses:
        '200':
          description: The file (types as for /web/{file}).
          content:
            text/javascript:
              schema:
                type: string
            application/wasm:
              schema:
                type: string
        '304':
          description: Unchanged.
        '404':
          $ref: '#/components/responses/Problem'
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: Required on /v1/* when the service runs with `--token`.
  headers:
    X-Request-Id:
      description: The request id (the client's when valid, else generated).
      schema:
        type: string
        pattern: '^[A-Za-z0-9._-]{1,64}$'
  parameters:
    jobId:
      name: id
      in: path
      required: true
      description: 32 hex digits (128 random bits).
      schema:
        type: string
        pattern: '^[0-9a-f]{32}$'
    model:
      name: model
      in: query
      description: Model name from `GET /v1/models` (default the default model).
      schema:
        type: string
    pipeline:
      name: pipeline
      in: query
      description: >-
        Mask volumes: `slice-aware` (default; reconstruction between the kept slices — cubic
        signed-distance interpolation with domed caps, windowed sinc, slice-consistency clamp,
        voxel-volume restore) or `cascade` (the paper's: Marching Cubes, then the learned stages).
        Meshes take `slice-aware` when they are Marching Cubes of a binary mask whose grid and mask
        can be recovered (see `X-Medmesh-Mesh-Grid`), the cascade otherwise.
      schema:
        type: string
        enum: [slice-aware, cascade]
    stages:
      name: stages
      in: query
      description: Run only the first N cascade stages (0 runs staircase detection only).
      schema:
        type: integer
        minimum: 0
    label:
      name: label
      in: query
      description: Masks only. The label whose surface is made (422 when the mask has no such voxel).
      schema:
        type: integer
        minimum: 1
    labels:
      name: labels
      in: query
      description: Masks only, `all`. One surface per label in one Draco mesh with a per-vertex `label` attribute.
      schema:
        const: all
    slice_direction:
      name: slice_direction
      in: query
      description: |
        `x`, `y`, `z` (world axes), `auto` (default: the volume's largest-spacing axis for masks,
        estimated from the surface for meshes) or a vector `X,Y,Z`.
      schema:
        type: string
        pattern: '^(x|y|z|auto|[-+0-9.eE]+,[-+0-9.eE]+,[-+0-9.eE]+)$'
    format:
      name: format
      in: query
      description: Output format.
      schema:
        enum: [drc, draco, ply, obj, stl]
        default: drc
    quantization:
      name: quantization
      in: query
      description: Draco position quantization bits (16 ≈ 0.004 mm on a 300 mm object).
      schema:
        type: integer
        minimum: 8
        maximum: 30
        default: 16
    frame:
      name: frame
      in: query
      description: Masks only. Output world frame; default the input's own (RAS for NIfTI, LPS for NRRD and DICOM SEG).
      schema:
        enum: [ras, lps]
    decimate:
      name: decimate
      in: query
      description: |
        After optimisation, quadric-error decimation (OpenMesh) to a face count (integer ≥ 4) or a
        fraction of the faces (0 < f < 1), stopped early by `decimate_error`.
      schema:
        type: number
        exclusiveMinimum: 0
    decimate_error:
      name: decimate_error
      in: query
      description: Error bound of the decimation in mm (no collapse whose quadric error exceeds its square).
      schema:
        type: number
        exclusiveMinimum: 0
        default: 0.1
  requestBodies:
    Input:
      required: true
      description: A mesh or a mask volume, raw with its media type or as the multipart field `file`.
      content:
        application/octet-stream:
          schema:
            type: string
            contentMediaType: application/octet-stream
        application/x-draco:
          schema:
            type: string
            contentMediaType: application/x-draco
        model/x-draco:
          schema:
            type: string
            contentMediaType: model/x-draco
        application/x-ply:
          schema:
            type: string
            contentMediaType: application/x-ply
        application/ply:
          schema:
            type: string
            contentMediaType: application/ply
        model/x-ply:
          schema:
            type: string
            contentMediaType: model/x-ply
        model/obj:
          schema:
            type: string
            contentMediaType: model/obj
        application/x-tgif:
          schema:
            type: string
            contentMediaType: application/x-tgif
        model/stl:
          schema:
            type: string
            contentMediaType: model/stl
        application/sla:
          schema:
            type: string
            contentMediaType: application/sla
        model/x.stl-binary:
          schema:
            type: string
            contentMediaType: model/x.stl-binary
        model/x.stl-ascii:
          schema:
            type: string
            contentMediaType: model/x.stl-ascii
        application/x-nifti:
          schema:
            type: string
            contentMediaType: application/x-nifti
        application/nifti:
          schema:
            type: string
            contentMediaType: application/nifti
        application/gzip:
          schema:
            type: string
            contentMediaType: application/gzip
        application/x-gzip:
          schema:
            type: string
            contentMediaType: application/x-gzip
        application/x-nrrd:
          schema:
            type: string
            contentMediaType: application/x-nrrd
        application/dicom:
          schema:
            type: string
            contentMediaType: application/dicom
        multipart/form-data:
          schema:
            type: object
            required: [file]
            properties:
              file:
                type: string
                contentMediaType: application/octet-stream
          encoding:
            file:
              contentType: application/octet-stream, application/x-draco, application/x-ply, model/obj, model/stl, application/x-nifti, application/gzip, application/x-nrrd, application/dicom
  responses:
    Mesh:
      description: The optimised mesh.
      headers:
        X-Request-Id:
          $ref: '#/components/headers/X-Request-Id'
        Server-Timing:
          description: Stage durations in ms.
          schema:
            type: string
        X-Medmesh-Version:
          description: Service version.
          schema:
            type: string
        X-Medmesh-Model:
          description: Model name.
          schema:
            type: string
        X-Medmesh-Model-Checksum:
          description: The model file's `sha256:<hex>`.
          schema:
            type: string
        X-Medmesh-Pipeline:
          description: >-
            The path that ran, `slice-aware` (mask volumes and Marching Cubes meshes whose grid was
            recovered, the default) or `cascade`.
          schema:
            type: string
            enum: [slice-aware, cascade]
        X-Medmesh-Slice-Prior:
          description: >-
            Whether the model's learned slice prior corrected the interpolation between the kept
            slices (slice-aware path with a model that has one); `false` for the cascade.
          schema:
            type: string
            enum: ["true", "false"]
        X-Medmesh-Mesh-Grid:
          description: >-
            Mesh uploads without `pipeline=cascade`: `recovered` when the mesh is Marching Cubes of a
            binary mask whose grid and mask came back (the slice-aware path ran), else
            `not recovered: <reason>` (the cascade ran).
          schema:
            type: string
        X-Medmesh-Frame:
          description: World frame of the output (RAS, LPS or unknown for plain mesh inputs).
          schema:
            type: string
        X-Medmesh-Faces:
          description: Faces of the output.
          schema:
            type: integer
        X-Medmesh-Vertices:
          description: Vertices of the output.
          schema:
            type: integer
        X-Medmesh-Volume-Before:
          description: Enclosed volume of the input surface in mm³ (for masks, the Marching Cubes surface).
          schema:
            type: number
        X-Medmesh-Volume-After:
          description: Enclosed volume of the output in mm³.
          schema:
            type: number
        X-Medmesh-Slice-Direction:
          description: Slice direction used, `X,Y,Z`.
          schema:
            type: string
        X-Medmesh-Slice-Direction-Estimated:
          description: Whether the slice direction was estimated from the surface.
          schema:
            type: boolean
        X-Medmesh-Labels:
          description: Masks with `label` or `labels=all`, the labels in vertex order.
          schema:
            type: string
        Content-Disposition:
          description: '`attachment; filename="result.<ext>"`.'
          schema:
            type: string
        ETag:
          description: Strong tag of the result bytes (first 128 bits of their SHA-256).
          schema:
            type: string
        Cache-Control:
          description: '`private, no-store` (patient data), as on every /v1/ response.'
          schema:
            type: string
      content:
        application/x-draco:
          schema:
            type: string
            contentMediaType: application/x-draco
        application/x-ply:
          schema:
            type: string
            contentMediaType: application/x-ply
        model/obj:
          schema:
            type: string
            contentMediaType: model/obj
        model/stl:
          schema:
            type: string
            contentMediaType: model/stl
    Problem:
      description: An error (RFC 9457).
      headers:
        X-Request-Id:
          $ref: '#/components/headers/X-Request-Id'
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/Problem'
    Unavailable:
      description: >-
        The queue is full, the service is shutting down, or (`--redis`) the shared job store is
        unreachable; the detail says which.
      headers:
        Retry-After:
          description: Seconds to wait before retrying.
          schema:
            type: integer
        X-Request-Id:
          $ref: '#/components/headers/X-Request-Id'
      content:
        application/problem+json:
          schema:
            $ref: '#/components/schemas/Problem'
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail, request_id]
      properties:
        type:
          type: string
          format: uri
          description: '`https://medmesh.dev/problems/<slug>`.'
        title:
          type: string
        status:
          type: integer
          minimum: 400
          maximum: 599
        detail:
          type: string
        request_id:
          type: string
        instance:
          type: string
        limit_bytes:
          type: integer
        allowed:
          type: array
          items:
            type: string
    Job:
      type: object
      required: [id, state, progress, cancel_requested, attempts, age_s, stats, error, expires_in_s, links]
      properties:
        id:
          type: string
          pattern: '^[0-9a-f]{32}$'
        state:
          enum: [queued, running, succeeded, failed, cancelled]
        progress:
          type: object
          required: [stage, fraction]
          properties:
            stage:
              type: string
              description: The stage last reported (decode, clean, detect, stage names of the cascade, decimate, encode).
            fraction:
              type: number
              minimum: 0
              maximum: 1
        cancel_requested:
          type: boolean
        attempts:
          type: integer
          minimum: 0
          description: >-
            Runs started so far. Above 1 when the replica running the job died and another one took
            it over (`--redis`); a job that ends `--redis-max-attempts` runs that way fails.
        age_s:
          type: number
        stats:
          $ref: '#/components/schemas/Stats'
        error:
          oneOf:
            - type: 'null'
            - $ref: '#/components/schemas/Problem'
        expires_in_s:
          type: [number, 'null']
          description: Seconds until a finished job is forgotten; null while it runs.
        links:
          type: object
          required: [self, result]
          properties:
            self:
              type: string
            result:
              type: string
    Stats:
      type: object
      description: Empty until the job succeeds.
      properties:
        pipeline:
          type: string
          enum: [slice-aware, cascade]
        slice_prior:
          type: boolean
          description: The model's learned slice prior corrected the interpolation (slice-aware path).
        model:
          type: string
        model_checksum:
          type: string
        version:
          type: string
        frame:
          type: string
        faces:
          type: integer
        vertices:
          type: integer
        volume_before:
          type: number
        volume_after:
          type: number
        slice_direction:
          type: array
          items:
            type: number
          minItems: 3
          maxItems: 3
        slice_direction_estimated:
          type: boolean
        staircase_vertices:
          type: integer
        stages:
          type: integer
        decimation:
          type: [object, 'null']
        mesh_grid:
          type: [object, 'null']
          description: Mesh uploads under the slice-aware pipeline; null otherwise.
          properties:
            recovered:
              type: boolean
            reason:
              type: string
            spacing_mm:
              type: [array, 'null']
              items:
                type: number
        surfaces:
          type: array
          items:
            type: object
            properties:
              label:
                type: integer
              faces:
                type: integer
              volume_before:
                type: number
              volume_after:
                type: number
        bytes:
          type: integer
        seconds:
          type: number
        stage_seconds:
          type: object
          additionalProperties:
            type: number
    ModelList:
      type: object
      required: [default, models, defaults, limits]
      properties:
        default:
          type: string
        models:
          type: array
          items:
            $ref: '#/components/schemas/Model'
        defaults:
          type: object
          properties:
            pipeline:
              type: object
              description: The path each input takes without `pipeline=`.
              properties:
                mask:
                  enum: [slice-aware, cascade]
                marching_cubes_mesh:
                  enum: [slice-aware, cascade]
                  description: Meshes whose Marching Cubes grid is recovered.
                mesh:
                  const: cascade
        limits:
          type: object
          properties:
            max_body_bytes:
              type: integer
            max_faces:
              type: integer
            max_voxels:
              type: integer
            deadline_s:
              type: number
            job_ttl_s:
              type: number
    Model:
      type: object
      required: [name, default, description, checksum, stages, mask_start, settings, slice_prior, provenance, card]
      properties:
        name:
          type: string
        default:
          type: boolean
        description:
          type: string
        checksum:
          type: string
        stages:
          type: integer
        mask_start:
          enum: [marching-cubes, shape-interpolation]
        settings:
          type: object
          description: >-
            The model's cascade settings as its file stores them (detection, laplacian, descriptor,
            vertex_update, mask_start, restore_volume); see proto/cascade-model.schema.json.
        slice_prior:
          type: [object, 'null']
          description: >-
            The learned slice prior the slice-aware path applies with this model (null: none):
            its band in slice spacings and hidden layer widths.
          properties:
            band_slices:
              type: number
            hidden:
              type: array
              items:
                type: integer
        provenance:
          type: object
          description: Training data, seed, command, validation metrics.
        card:
          type: [string, 'null']
          description: The model card (`<name>.md` next to the model file).
    Readiness:
      type: object
      required: [status, reasons, queue_depth, queue_capacity, workers_busy, models]
      properties:
        status:
          enum: [ready, not ready]
        reasons:
          type: array
          items:
            type: string
        queue_depth:
          type: integer
        queue_capacity:
          type: integer
        workers_busy:
          type: integer
        models:
          type: integer
        job_store:
          enum: [memory, redis]
          description: Where asynchronous jobs live (`--redis`); a reason names an unreachable store.
