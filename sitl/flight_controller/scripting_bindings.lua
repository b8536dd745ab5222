-- ArduPilot's C scripting bindings as the SITL's ScriptHost models them (docs/firmware/ardupilot.md AP-SCR-7); no FC runs this file
local py, steps_limit = ...
local NUM_SERVO_CHANNELS, COMM_BUFFERS, MAX_FUNCTION, MAX_MOTORS = 32, 8, 199, 32

-- errors raised in C bindings carry no position (luaL_where of a C function is empty)
local function fail(i, name, what)
  error(string.format("bad argument #%d to '%s' (%s)", i, name, what), 0)
end
local function argcheck(name, n, want)
  if n > want then fail(n, name, "too many arguments") end
  if n < want then fail(n, name, "too few arguments") end
end
local function int(name, i, v, lo, hi)
  if type(v) ~= "number" then fail(i, name, "number expected, got " .. type(v)) end
  local k = math.tointeger(v)
  if k == nil then fail(i, name, "number has no integer representation") end
  if lo ~= nil and (k < lo or k > hi) then fail(i, name, "argument out of range") end
  return k
end
local function num(name, i, v)
  if type(v) ~= "number" then fail(i, name, "number expected, got " .. type(v)) end
  return v
end
local function str(name, i, v)
  if type(v) ~= "string" and type(v) ~= "number" then
    fail(i, name, "string expected, got " .. type(v))
  end
  return tostring(v)
end

-- uint32_t_ud
local U32 = {}
local function u32(v) return setmetatable({v = v & 0xFFFFFFFF}, U32) end
local function raw(x) if getmetatable(x) == U32 then return x.v end return int("uint32_t", 1, x) end
U32.__index = {toint = function(self) return self.v end,
               tofloat = function(self) return self.v + 0.0 end}
U32.__add = function(a, b) return u32(raw(a) + raw(b)) end
U32.__sub = function(a, b) return u32(raw(a) - raw(b)) end
U32.__lt = function(a, b) return raw(a) < raw(b) end
U32.__le = function(a, b) return raw(a) <= raw(b) end
U32.__eq = function(a, b) return raw(a) == raw(b) end
U32.__tostring = function(a) return tostring(a.v) end

local env = {}
for _, k in ipairs({"assert", "error", "ipairs", "next", "pairs", "pcall", "rawequal",
                    "rawget", "rawlen", "rawset", "select", "setmetatable", "getmetatable",
                    "tonumber", "tostring", "type", "xpcall", "_VERSION"}) do
  env[k] = _G[k]
end
env.math, env.string, env.table, env.utf8 = math, string, table, utf8

env.millis = function(...) argcheck("millis", select("#", ...), 0); return u32(py.millis()) end
env.uint32_t = function(v) return u32(v == nil and 0 or math.floor(v)) end

env.arming = {is_armed = function(...)
  argcheck("is_armed", select("#", ...), 1); return py.armed() end}

env.SRV_Channels = {
  find_channel = function(...)
    argcheck("find_channel", select("#", ...), 2)
    local _, fn = ...
    return py.find_channel(int("find_channel", 2, fn, 0, MAX_FUNCTION))
  end,
  set_output_pwm_chan_timeout = function(...)
    local name = "set_output_pwm_chan_timeout"
    argcheck(name, select("#", ...), 4)
    local _, chan, pwm, timeout = ...
    py.set_output(int(name, 2, chan, 0, NUM_SERVO_CHANNELS - 1), int(name, 3, pwm) & 0xFFFF,
                  int(name, 4, timeout) & 0xFFFF)
  end,
  set_output_scaled = function(...)
    argcheck("set_output_scaled", select("#", ...), 3)
    local _, fn, v = ...
    py.set_scaled(int("set_output_scaled", 2, fn, 0, MAX_FUNCTION), num("set_output_scaled", 3, v))
  end,
  set_range = function(...)
    argcheck("set_range", select("#", ...), 3)
    local _, fn, v = ...
    py.set_type(int("set_range", 2, fn, 0, MAX_FUNCTION), false, int("set_range", 3, v) & 0xFFFF)
  end,
  set_angle = function(...)
    argcheck("set_angle", select("#", ...), 3)
    local _, fn, v = ...
    py.set_type(int("set_angle", 2, fn, 0, MAX_FUNCTION), true, int("set_angle", 3, v) & 0xFFFF)
  end,
  get_emergency_stop = function(...)
    argcheck("get_emergency_stop", select("#", ...), 1); return py.estop() end,
}

env.param = {
  get = function(...)
    argcheck("get", select("#", ...), 2)
    local _, name = ...
    return py.get_param(str("get", 2, name))
  end,
  add_table = function(...)
    argcheck("add_table", select("#", ...), 4)
    local _, key, prefix, n = ...
    return py.add_table(int("add_table", 2, key, 0, 200), str("add_table", 3, prefix),
                        int("add_table", 4, n, 1, 63))
  end,
  add_param = function(...)
    argcheck("add_param", select("#", ...), 5)
    local _, key, idx, name, default = ...
    return py.add_param(int("add_param", 2, key, 0, 200), int("add_param", 3, idx, 1, 63),
                        str("add_param", 4, name), num("add_param", 5, default))
  end,
}

env.mavlink = {
  init = function(...)
    argcheck("init", select("#", ...), 3)
    local _, queue, nmsgs = ...
    py.mavlink_init(int("init", 2, raw(queue), 0, 25), int("init", 3, raw(nmsgs), 0, 25))
  end,
  register_rx_msgid = function(...)
    argcheck("register_rx_msgid", select("#", ...), 2)
    local _, id = ...
    local r = py.register(int("register_rx_msgid", 2, raw(id), 0, (1 << 24) - 1))
    if r == nil then error("no registrations free", 0) end
    return r
  end,
  receive_chan = function(...)
    argcheck("receive_chan", select("#", ...), 1)
    local msg, chan, stamp = py.receive()
    if msg == false then error("RX not initialized", 0) end
    if msg == nil then return end
    return msg, chan, u32(stamp)
  end,
  send_chan = function(...)
    argcheck("send_chan", select("#", ...), 4)
    local _, chan, id, payload = ...
    chan = int("send_chan", 2, chan, 0, COMM_BUFFERS - 1)
    id = int("send_chan", 3, id, 0, (1 << 24) - 1)
    payload = str("send_chan", 4, payload)
    local r = py.send(chan, id, payload)
    if r == 0 then error(string.format("Unknown MAVLink message ID (%d)", id), 0) end
    if r == nil then return end
    return r
  end,
}

env.gcs = {send_text = function(...)
  argcheck("send_text", select("#", ...), 3)
  local _, severity, text = ...
  py.send_text(int("send_text", 2, severity, 0, 7), str("send_text", 3, text))
end}

env.MotorsMatrix = {init = function(...)
  argcheck("init", select("#", ...), 2)
  local _, n = ...
  return py.motors_init(int("init", 2, n, 0, MAX_MOTORS))
end}

-- lua_scripts::hook: over the limit, error out and keep erroring so pcall cannot hold on;
-- back in the runner (ArduPilot's C side) the hook is done
local overtime = false
local run
local function hook()
  local where = debug.getinfo(2, "f")
  if where ~= nil and where.func == run then
    debug.sethook()
    return
  end
  overtime = true
  debug.sethook(hook, "", 1)
  error("Exceeded CPU time", 2)
end

function run(fn)
  overtime = false
  debug.sethook(hook, "", steps_limit)
  local r = table.pack(pcall(fn))
  debug.sethook()
  if not r[1] then
    if overtime then return "overtime", nil, nil end
    local m = r[2]
    if type(m) == "number" then m = tostring(m) end
    if type(m) ~= "string" then m = "<error>" end
    return "error", m, nil
  end
  local n = r.n - 1
  if n == 0 then return "done", nil, nil end
  if n ~= 2 then return "count", n, nil end
  if type(r[3]) ~= "number" then return "no_delay", type(r[3]), nil end
  if type(r[2]) ~= "function" then return "no_function", type(r[2]), nil end
  return "ok", r[2], r[3]
end

local function load_script(source, chunkname)
  local chunk, err = load(source, chunkname, "t", env)
  return chunk, err
end

return run, load_script
