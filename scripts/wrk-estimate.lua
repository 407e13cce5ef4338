-- wrk script: POST /v1/estimate with the body of a file, e.g. the one
-- `mocapnet-client loadtest --print-body` writes (client/README.md):
--   wrk -t1 -c8 -d5s -s scripts/wrk-estimate.lua http://127.0.0.1:8080 -- body.json
-- Non-2xx replies are counted by wrk ("Non-2xx or 3xx responses").
local request_text

function init(args)
  local path = args[1] or "body.json"
  local file = assert(io.open(path, "rb"), "cannot open " .. path)
  local body = file:read("*a")
  file:close()
  request_text = wrk.format("POST", "/v1/estimate", {["Content-Type"] = "application/json"}, body)
end

function request()
  return request_text
end
