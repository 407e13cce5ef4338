openapi: 3.1.0
info:
  title: mocapnet-server HTTP/JSON API
  version: "1"
  description: |
    2D human keypoints in, 3D motion out as BVH motion rows on the canonical
    armature (132 channels, GET /v1/skeleton). The same operations exist over
    ZeroMQ (zmq.md). Request and reply bodies are described by the JSON
    Schemas in schemas/ (one file per shape, shared with the ZeroMQ
    document); the server's tests validate real replies against them
    (server/src/proto_test.cpp).

    Keypoints come in any layout of core/include/mocapnet/keypoints.h
    ("format": body25, coco18, coco17, internal, halpe26, coco-wholebody,
    mediapipe33), in pixels or normalized ("coordinates": auto, normalized,
    pixels); estimate, bvh and session-open requests may give the lens
    ("camera": {"fov": degrees} or {"fx", "fy", "cx", "cy"}), which sets how
    pixels are normalized and so where the root is placed
    (schemas/frames.schema.json).

    Every refused request gets a 4xx/5xx status and an error body
    (schemas/error.schema.json) whose code is one of:
    400 invalid_json, invalid_request, invalid_keypoints, unknown_lambda;
    401 unauthorized (API keys configured and none or a wrong one given);
    404 unknown_session, not_found; 410 session_expired;
    409 out_of_order (earlier numbered frames never arrived),
    already_appended (a numbered append repeated: harmless for a retry),
    session_conflict (shared session store: other replicas changed the
    session on every attempt; with Retry-After);
    413 body_too_large, too_many_frames, session_full;
    429 rate_limited, too_many_client_sessions (with Retry-After);
    503 too_many_sessions, shutting_down, server_busy (the server holds
    --max-request-bytes of requests), too_many_connections (the client's
    address has --max-connections-per-client open), too_many_streams
    (--max-event-streams event streams are open), session_store_unavailable
    (--session-store redis://...: Redis does not answer; nothing of the
    request was applied, and /readyz answers 503 meanwhile) (with
    Retry-After), viewer_not_built (GET /viewer on a server built without
    the viewer's npm packages); 500 internal. Framing errors, answered before routing and followed by
    closing the connection: 400 invalid_request (malformed request line or
    header, Content-Length not a whole number, both Content-Length and
    Transfer-Encoding); 408 request_timeout (head and body not complete
    within --read-timeout of the first byte); 411 length_required (POST
    without Content-Length or chunked body); 413 body_too_large (also for
    chunked bodies, and before "100 Continue"); 414 uri_too_long (request
    line over 8 KiB); 417 expectation_failed; 431 headers_too_large (head
    over 16 KiB or 100 header lines); 501 not_implemented (unknown method or
    transfer coding); 505 http_version_not_supported. Pipelined requests
    are answered in order.

    Several people (schemas/frames.schema.json): a frame may hold several
    people, {"people": [person, ...]} (an OpenPose document as it stands, or
    persons of "body" fields; at most 16; optional "person_id", the
    detector's identity). Sessions and /v1/bvh track them across frames
    (core/include/mocapnet/tracking.h: detector ids, then Hungarian
    assignment by keypoint distance with motion prediction). "people":
    "main" (default) keeps the main performer, chosen at the start (the
    largest, most central person) and kept by the tracker, as
    `mocapnet convert` does; "people": "all" gives every tracked person its
    own motion, named by its track id ("person"), the same files as
    `mocapnet convert --people all`: append replies give per frame the rows
    of the people in it, GET /v1/sessions/{id}/people lists the people, GET
    /v1/sessions/{id}/bvh?person=K returns one person's BVH, and /v1/bvh
    returns every person's BVH in one JSON reply
    (schemas/bvh-people-reply.schema.json). All people of a request go
    through one batched forward pass. In an "all" session --max-session-frames
    bounds the person-frames (every person's frames, plus one per track
    started). /v1/estimate takes each frame's most confident person.

    Refinement (optional, "refine" on /v1/estimate, /v1/bvh and
    /v1/sessions; schemas/refine.schema.json): the networks' pose is fitted
    to the request's keypoints (core/include/mocapnet/refine.h); off unless
    asked. Estimate replies and opened sessions record every refinement
    setting ("refine"), BVH replies as one line. A server whose models folder
    has no channel-limits.json refuses "refine" on (400 invalid_request).

    Proportions (optional, "proportions" on /v1/estimate, /v1/bvh and
    /v1/sessions, with "refine" on; schemas/proportions.schema.json): the
    performer's segment lengths for the refinement's kinematics (the BVH
    stays on the canonical armature; core/include/mocapnet/proportions.h).
    "off" (when absent): the armature's own; an array of 8 factors in
    [0.5, 1.5] (spine, neck, shoulder_width, upper_arm, forearm, hip_width,
    thigh, shin); "auto": estimated from the whole sequence as `mocapnet
    convert --proportions auto` (its default) does. /v1/bvh estimates them
    from the request's frames; a session refines its appended (live) frames
    through the armature's lengths and its BVH through the lengths estimated
    from every frame so far, so the complete BVH equals /v1/bvh and convert
    with the same frames; /v1/estimate refuses "auto" (its frames are
    independent: one frame cannot estimate them). Replies record the setting
    ("proportions"; BVH files in X-Mocapnet-Proportions, "auto: spine=1.020,
    ..." with the factors found, ZeroMQ "proportions_estimated").

    Floor (optional, "floor": true / false or "on" / "off" on /v1/bvh and
    /v1/sessions; off when absent; core/include/mocapnet/floor.h): the BVH
    is written upright, the floor at Y = 0, the first frame's root above the
    origin and world +Z the camera's viewing direction along the floor, with
    the camera's pitch, roll and height learnt from the whole sequence and
    planted feet locked. BVH replies record the floor found as one line
    ("floor": "floor: pitch 14.8 deg, roll -0.3 deg, camera 1496 mm above
    it (812 contact foot-frames)"), opened sessions the setting ("floor":
    true). A session's appended frames are reported upright with the floor
    estimated from the frames so far once 30 have arrived (re-estimated
    every 30 frames from the latest 900, no foot locking; in the camera
    frame before); its BVH uses the whole sequence. /v1/estimate keeps the
    camera frame (a single frame has no floor to learn) and refuses
    "floor": true (400 invalid_request).

    Access control (optional, mocapnet-server --api-keys-file): every route
    but /healthz and /readyz then needs "Authorization: Bearer <key>" (the
    scheme in any case), or, from a browser, "Authorization: Basic" with the
    key as the password (any user name); a 401 challenges both. A session
    belongs to the key that opened it: for every other key its routes
    answer 404 unknown_session.

    Live events (GET /v1/sessions/{id}/events, Server-Sent Events): each
    appended frame's row as it is estimated, for browsers (the viewer at
    GET /viewer) and other followers. Each stream has its own queue of 120
    events: a follower that does not keep up loses the oldest (a "skipped"
    event says how many) and never slows appends or other followers; one
    that stops reading is dropped after --read-timeout. A stream holds an
    HTTP thread while open, so at most --max-event-streams (16, and at most
    half of --threads) are open at once.

    Limits (mocapnet-server --help; defaults): body 8 MiB, 1024 frames per
    request, 64 open sessions, 18000 frames per session, sessions closed
    after 300 s without requests.
servers:
  - url: http://127.0.0.1:8080
paths:
  /healthz:
    get:
      summary: The process is alive.
      responses:
        "200":
          description: alive
          content:
            application/json:
              schema: {type: object, required: [status], properties: {status: {const: alive}}}
  /readyz:
    get:
      summary: Models are loaded and the server accepts work.
      responses:
        "200":
          description: ready, with the loaded lambdas
          content:
            application/json:
              schema:
                type: object
                required: [status, lambdas]
                properties:
                  status: {const: ready}
                  lambdas: {type: array, items: {type: number}}
        "503":
          description: shutting down (shutting_down), or the shared session store does not answer (session_store_unavailable)
          content:
            application/json:
              schema: {$ref: "schemas/error.schema.json"}
  /metrics:
    get:
      summary: Prometheus metrics (text format 0.0.4).
      description: |
        mocapnet_requests_total{protocol,route,code}, mocapnet_request_errors_total{protocol,route,error},
        mocapnet_request_duration_seconds{protocol,route} (histogram), mocapnet_batch_frames{lambda}
        (histogram of frames per forward pass), mocapnet_frames_estimated_total{lambda},
        mocapnet_sessions_open, mocapnet_sessions_opened_total, mocapnet_sessions_expired_total;
        with --session-store redis://...: mocapnet_session_store_seconds{op} (histogram of Redis round
        trips), mocapnet_session_store_errors_total{op}, mocapnet_session_replayed_frames_total.
      responses:
        "200":
          description: metrics
          content:
            text/plain:
              schema: {type: string}
  /v1/models:
    get:
      summary: The loaded models (lambda, classes, parameter counts, armature).
      responses:
        "200":
          description: models
          content:
            application/json:
              schema: {$ref: "schemas/models-reply.schema.json"}
  /v1/skeleton:
    get:
      summary: The BVH HIERARCHY the motion rows belong to, and the name of each row value.
      responses:
        "200":
          description: skeleton
          content:
            application/json:
              schema: {$ref: "schemas/skeleton-reply.schema.json"}
  /v1/estimate:
    post:
      summary: One frame or a list of frames of 2D keypoints to BVH motion rows.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/estimate-request.schema.json"}
      responses:
        "200":
          description: one result per frame, in order
          content:
            application/json:
              schema: {$ref: "schemas/estimate-reply.schema.json"}
        "400": {$ref: "#/components/responses/Error"}
        "413": {$ref: "#/components/responses/Error"}
  /v1/bvh:
    post:
      summary: Frames to a complete BVH file in one request (no session).
      description: |
        The file equals the BVH of a session that received the same frames.
        With "people": "all", a JSON reply instead: every tracked person's
        BVH (people[k].bvh is `mocapnet convert --people all`'s
        person-<k>.bvh) with its first and last frame.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/estimate-request.schema.json"}
      responses:
        "200":
          description: a BVH file (T-pose first frame, then one frame per input frame)
          headers:
            Content-Disposition: {schema: {type: string}, description: attachment; filename="mocapnet.bvh"}
            X-Mocapnet-Temporal: {schema: {type: string}, description: the temporal settings as one line}
            X-Mocapnet-Floor: {schema: {type: string}, description: 'the floor found ("floor: pitch 14.8 deg, roll -0.3 deg, camera 1496 mm above it (812 contact foot-frames)") or "floor: off (camera frame)"'}
            X-Mocapnet-Proportions: {schema: {type: string}, description: 'the refinement''s segment lengths: "off", the factors given ("spine=1.000,neck=1.000,...") or "auto: spine=1.020,..." with those estimated'}
          content:
            application/x-bvh:
              schema: {type: string}
            application/json:
              schema: {$ref: "schemas/bvh-people-reply.schema.json"}
        "400": {$ref: "#/components/responses/Error"}
        "413": {$ref: "#/components/responses/Error"}
  /v1/sessions:
    get:
      summary: The caller's open sessions.
      description: |
        Sessions belong to the client that opened them: with API keys its key, without them its address. Each
        with its settings and the frames appended so far, oldest first.
      responses:
        "200":
          description: the caller's open sessions
          content:
            application/json:
              schema: {$ref: "schemas/sessions-list-reply.schema.json"}
    post:
      summary: Open a streaming session.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/session-open-request.schema.json"}
      responses:
        "201":
          description: the session
          content:
            application/json:
              schema: {$ref: "schemas/session-opened.schema.json"}
        "400": {$ref: "#/components/responses/Error"}
        "503": {$ref: "#/components/responses/Error"}
  /v1/sessions/{id}/frames:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    post:
      summary: Append frames in order; returns their rows.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "schemas/append-request.schema.json"}
      responses:
        "200":
          description: the rows of the appended frames
          content:
            application/json:
              schema: {$ref: "schemas/append-reply.schema.json"}
        "400": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "409": {$ref: "#/components/responses/Error"}
        "410": {$ref: "#/components/responses/Error"}
        "413": {$ref: "#/components/responses/Error"}
  /v1/sessions/{id}/bvh:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
      - name: person
        in: query
        required: false
        description: |
          "people": "all" sessions only, and required there: the person (a
          track id, GET /v1/sessions/{id}/people) whose BVH to return. Not a
          whole number in [0, 1000000000], given twice, or given to a "main"
          session: 400 invalid_request; no such confirmed person: 404 not_found.
        schema: {type: integer, minimum: 0, maximum: 1000000000}
    get:
      summary: The complete BVH file of the session so far (of one person in an "all" session).
      description: |
        Header, a T-pose first frame, then every appended frame in order; Frames counts them all and Frame Time is 1/fps.
        Of a person (?person=K): a T-pose frame, then one frame per frame from its first to its last detection
        (`mocapnet convert --people all`'s person-<k>.bvh).
      responses:
        "200":
          description: a BVH file
          headers:
            Content-Disposition: {schema: {type: string}, description: attachment; filename="mocapnet-<id>.bvh"}
            X-Mocapnet-Temporal: {schema: {type: string}, description: the temporal settings as one line}
            X-Mocapnet-Floor: {schema: {type: string}, description: the floor found over the whole session, or "floor: off (camera frame)"}
            X-Mocapnet-Proportions: {schema: {type: string}, description: 'the session''s "proportions": "off", the factors, or "auto: spine=1.020,..." with those estimated from every frame'}
          content:
            application/x-bvh:
              schema: {type: string}
        "400": {$ref: "#/components/responses/Error"}
        "404": {$ref: "#/components/responses/Error"}
        "410": {$ref: "#/components/responses/Error"}
  /v1/sessions/{id}/people:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: The people tracked in the session (person id, first and last frame, frame counts).
      responses:
        "200":
          description: the confirmed tracks, by first appearance
          content:
            application/json:
              schema: {$ref: "schemas/people-reply.schema.json"}
        "404": {$ref: "#/components/responses/Error"}
        "410": {$ref: "#/components/responses/Error"}
  /v1/sessions/{id}/events:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    get:
      summary: Follow the session live (Server-Sent Events), each appended frame's row as it is estimated.
      description: |
        text/event-stream (schemas/session-events.schema.json): `event: session` (the session as it stands), then
        `event: frame` per appended frame (`id:` the frame number; the data is the frame's entry of the append reply
        plus "frame"), `event: skipped` when this stream's queue of 120 events overflowed (the oldest frames were
        dropped; the number dropped), `event: end` when the session is closed or expires, and `: keep-alive`
        comments after 15 s without frames. A follower that stops reading is dropped when a write waited
        --read-timeout. The errors of the session's other routes come as JSON before the stream starts.
      responses:
        "200":
          description: the event stream
          content:
            text/event-stream:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Error"}
        "410": {$ref: "#/components/responses/Error"}
        "503": {$ref: "#/components/responses/Error"}
  /v1/sessions/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: string}}
    delete:
      summary: End the session.
      responses:
        "200":
          description: closed
          content:
            application/json:
              schema: {$ref: "schemas/session-closed.schema.json"}
        "404": {$ref: "#/components/responses/Error"}
        "410": {$ref: "#/components/responses/Error"}
  /viewer:
    get:
      summary: The browser viewer (viewer/), a page that follows live sessions and plays dropped files.
      description: |
        On with --viewer on, or by default (auto) when --http is a loopback address; the same access control as
        every route. It loads nothing from other hosts (Content-Security-Policy: default-src 'self').
      responses:
        "200":
          description: the page
          content:
            text/html:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Error"}
        "503": {$ref: "#/components/responses/Error"}
  /viewer/{file}:
    parameters:
      - {name: file, in: path, required: true, schema: {type: string}}
    get:
      summary: The viewer's scripts and style (app.js, style.css), as built into the folder beside the server.
      responses:
        "200":
          description: the file
          content:
            text/javascript:
              schema: {type: string}
            text/css:
              schema: {type: string}
        "404": {$ref: "#/components/responses/Error"}
        "503": {$ref: "#/components/responses/Error"}
components:
  responses:
    Error:
      description: the request was refused; the body says why and where
      content:
        application/json:
          schema: {$ref: "schemas/error.schema.json"}
