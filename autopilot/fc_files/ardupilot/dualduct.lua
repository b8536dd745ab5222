-- dualduct.lua: the companion's actuator commands -> six Script outputs, with its own failsafe.
--
-- ArduPilot 4.4 and newer (Lua 5.3 scripting). Copy to the SD card's APM/scripts/ (SITL:
-- ./scripts/) with `dualduct firmware ardupilot-lua --out DIR`, which prints the parameters.
--
-- What it does, every UPDATE_MS:
-- * drains the MAVLink queue of SET_ACTUATOR_CONTROL_TARGET (id 139) messages and accepts one
--   only with a good checksum, from DD_SYSID/DD_COMPID, addressed to this vehicle, group 0,
--   and six finite controls in range (thrust 0..1, tilts -1..1);
-- * while armed and the last accepted command is at most DD_TIMEOUT_MS old, drives the outputs
--   whose SERVOn_FUNCTION is Script1..6 (94..99) = T1, T2, alpha1, alpha2, beta1, beta2 with the
--   airframe's PWM mapping (autopilot/vehicle/actuators.py: thrust 0 at SERVOn_MIN, tilts 0 at
--   SERVOn_TRIM, SERVOn_REVERSED swaps); otherwise (disarmed, command timeout, motor emergency
--   stop) thrust to minimum and tilts to trim;
-- * counts rejected commands, reports them as NAMED_VALUE_INT "DD_REJECT" and STATUSTEXT.
--
-- Why SET_ACTUATOR_CONTROL_TARGET: neither GCS_MAVLINK::handle_message (GCS_Common.cpp) nor
-- GCS_MAVLINK_Copter::handle_message (ArduCopter/GCS_Mavlink.cpp) has a case for it (the stored
-- ArduPilot master), so nothing else acts on it;
-- it carries the six normalised floats as the autopilot computes them (no PWM quantisation
-- on the wire), the answered state's time_usec, and target_system/target_component, by which
-- ArduPilot's router (MAVLink_routing::check_and_forward) keeps commands for other vehicles
-- away from this one. Our autopilot encodes it already (autopilot/wire/output_profiles.py).
--
-- Outputs are written with SRV_Channels:set_output_pwm_chan_timeout(chan, pwm, timeout_ms),
-- refreshed every run with a timeout of DD_TIMEOUT_MS: if this script dies (a Lua error, the
-- CPU limit), the overrides expire by themselves within DD_TIMEOUT_MS (SRV_Channels.cpp
-- set_output_pwm_chan_timeout: a count of main loops, decremented in SRV_Channels::calc_pwm)
-- and the channels fall back to their function's scaled output, which this script keeps at 0
-- on a range (thrust: SERVOn_MIN, SERVOn_MAX if reversed) or angle (tilts: SERVOn_TRIM) output
-- (SRV_Channel.cpp pwm_from_range / pwm_from_angle). set_output_scaled() after every override
-- clears the channel's have_pwm_mask bit (SRV_Channels::set_output_scaled), without which
-- older firmware holds the last PWM after the override expires.
--
-- Arming: ArduCopter arms only when its motors initialised (AP_Arming_Copter::motor_checks,
-- motors->initialised_ok()). With FRAME_CLASS = 15 (scripting matrix) AP_MotorsMatrix::init
-- waits for the script; MotorsMatrix:init(0) with no motors added sets initialised_ok
-- (AP_MotorsMatrix::init(expected_num_motors): expected == number of enabled motors), and
-- the multicopter arming check of "no SERVOx_FUNCTION set to MotorN" loops over enabled
-- motors only. So Copter arms and mixes nothing; the fans obey this script alone.
--
-- Bindings, each checked against libraries/AP_Scripting/docs/docs.lua and
-- generator/description/bindings.desc (names and signatures quoted where used):
--   millis() -> uint32_t_ud; uint32_t_ud:toint() -> integer
--   mavlink:init(queue_size, num_msgs)  (lua_bindings.cpp lua_mavlink_init: queue first;
--       docs.lua names them (num_rx_msgid, msg_queue_length), the C++ reads queue_size first)
--   mavlink:register_rx_msgid(msg_id) -> boolean
--   mavlink:receive_chan() -> string (the mavlink_message_t structure), chan, uint32_t_ud
--   mavlink:send_chan(chan, msgid, payload) -> boolean|nil
--   param:add_table(table_key, prefix, num_params) -> boolean
--   param:add_param(table_key, param_num, name, default_value) -> boolean
--   param:get(name) -> number|nil
--   SRV_Channels:find_channel(function_num) -> integer|nil (0-based)
--   SRV_Channels:set_output_pwm_chan_timeout(chan, pwm, timeout_ms)
--   SRV_Channels:set_output_scaled(function_num, value), :set_range(function_num, range),
--   :set_angle(function_num, angle), :get_emergency_stop() -> boolean
--   arming:is_armed() -> boolean
--   gcs:send_text(severity, text)
--   MotorsMatrix:init(expected_num_motors) -> boolean
-- gcs has send_named_float but no integer variant (docs.lua, bindings.desc), so NAMED_VALUE_INT
-- is packed here and sent with mavlink:send_chan.

local SCRIPT_FUNCTIONS = {94, 95, 96, 97, 98, 99} -- SERVOn_FUNCTION Script1..Script6
local IS_THRUST = {true, true, false, false, false, false}
local NAMES = {"T1", "T2", "alpha1", "alpha2", "beta1", "beta2"}

local UPDATE_MS = 2          -- run period [ms]; the companion commands at 250 Hz (4 ms)
local QUEUE_DEPTH = 5        -- mavlink:init queue: a flood beyond it is dropped by ArduPilot
local REPORT_MS = 1000       -- NAMED_VALUE_INT period [ms], and STATUSTEXT rate limit
local FRAME_CLASS_SCRIPTING_MATRIX = 15

local MSG_SET_ACTUATOR_CONTROL_TARGET = 139
local CRC_EXTRA_SET_ACTUATOR_CONTROL_TARGET = 168
local PAYLOAD_LEN = 43       -- time_usec u64, controls f32[8], group_mlx, target_sys, target_comp
local MSG_NAMED_VALUE_INT = 252
local COUNTER_NAME = "DD_REJECT"

local MAV_SEVERITY_CRITICAL, MAV_SEVERITY_WARNING, MAV_SEVERITY_INFO = 2, 4, 6

-- mavlink_message_t as the bindings pass it (lua_mavlink_receive_chan pushes sizeof(msg)):
-- 291 bytes with a 1-byte sysid (payload from byte 13), 298 with the MAVLink 2.1 4-byte sysid
-- (payload from byte 16), as in modules/MAVLink/mavlink_msgs.lua sysid32_layout().
local STRUCT_NARROW, STRUCT_WIDE = 291, 298

-- parameters DD_SYSID, DD_COMPID, DD_TIMEOUT_MS
local PARAM_TABLE_KEY = 72
local PARAM_PREFIX = "DD_"
assert(param:add_table(PARAM_TABLE_KEY, PARAM_PREFIX, 3), "DD: could not add the param table")
assert(param:add_param(PARAM_TABLE_KEY, 1, "SYSID", 1), "DD: could not add DD_SYSID")
assert(param:add_param(PARAM_TABLE_KEY, 2, "COMPID", 191), "DD: could not add DD_COMPID")
assert(param:add_param(PARAM_TABLE_KEY, 3, "TIMEOUT_MS", 20), "DD: could not add DD_TIMEOUT_MS")

local function get_param(name)
  local value = param:get(name)
  if value == nil then
    error("DD: parameter " .. name .. " missing")
  end
  return value
end

local companion_sysid = math.tointeger(get_param("DD_SYSID"))
local companion_compid = math.tointeger(get_param("DD_COMPID"))
local timeout_ms = math.tointeger(get_param("DD_TIMEOUT_MS"))
if companion_sysid == nil or companion_compid == nil or timeout_ms == nil
    or timeout_ms < 1 or timeout_ms > 1000 then
  error("DD: DD_SYSID, DD_COMPID must be integers, DD_TIMEOUT_MS 1..1000")
end
-- SYSID_THISMAV (ArduPilot 4.4..4.6); MAV_SYSID for firmware that renamed it
local own_sysid = param:get("SYSID_THISMAV") or get_param("MAV_SYSID")
local OWN_COMPID = 1 -- MAV_COMP_ID_AUTOPILOT1, ArduPilot's component

-- arming without mixed motors: see the header
if param:get("FRAME_CLASS") == FRAME_CLASS_SCRIPTING_MATRIX then
  if not MotorsMatrix:init(0) then
    error("DD: MotorsMatrix:init(0) failed")
  end
else
  gcs:send_text(MAV_SEVERITY_WARNING, "DD: FRAME_CLASS is not 15, Copter will mix its motors")
end

-- the six outputs, in the airframe's order
local outputs = {}
for i, fn in ipairs(SCRIPT_FUNCTIONS) do
  local chan = SRV_Channels:find_channel(fn)
  if chan == nil then
    error(string.format("DD: no SERVOn_FUNCTION = %d (Script%d, %s)", fn, i, NAMES[i]))
  end
  local n = chan + 1
  local lo = math.tointeger(get_param(string.format("SERVO%d_MIN", n)))
  local hi = math.tointeger(get_param(string.format("SERVO%d_MAX", n)))
  local trim = math.tointeger(get_param(string.format("SERVO%d_TRIM", n)))
  local rev = get_param(string.format("SERVO%d_REVERSED", n)) ~= 0
  if lo == nil or hi == nil or trim == nil or not (lo < hi and lo <= trim and trim <= hi) then
    error(string.format("DD: SERVO%d_MIN/TRIM/MAX not increasing", n))
  end
  outputs[i] = {fn = fn, chan = chan, lo = lo, hi = hi, trim = trim, rev = rev,
                thrust = IS_THRUST[i]}
  -- what the channel shows when an override expires: scaled 0 of a range (thrust) or an
  -- angle (tilt) output
  if IS_THRUST[i] then
    SRV_Channels:set_range(fn, 1000)
  else
    SRV_Channels:set_angle(fn, 1000)
  end
  SRV_Channels:set_output_scaled(fn, 0)
end

-- round half to even, as Python's round() in autopilot/vehicle/actuators.py
local function round_even(x)
  local f = math.floor(x)
  local d = x - f
  if d > 0.5 or (d == 0.5 and f % 2 == 1) then
    f = f + 1
  end
  return math.tointeger(f)
end

-- normalised value -> PWM [us]: autopilot/vehicle/actuators.py _unit_to_pwm, same operations
local function to_pwm(x, o)
  if o.rev then
    if o.thrust then x = 1.0 - x else x = -x end
  end
  local pwm
  if o.thrust then
    pwm = o.lo + x * (o.hi - o.lo)
  elseif x >= 0.0 then
    pwm = o.trim + x * (o.hi - o.trim)
  else
    pwm = o.trim + x * (o.trim - o.lo)
  end
  return round_even(pwm)
end

for _, o in ipairs(outputs) do
  o.safe = o.thrust and to_pwm(0.0, o) or o.trim
end

-- x25 CRC (MAVLink's crc_accumulate), table driven to stay well inside SCR_VM_I_COUNT
local CRC_TABLE = {}
for b = 0, 255 do
  local tmp = b
  tmp = (tmp ~ (tmp << 4)) & 0xFF
  CRC_TABLE[b] = ((tmp << 8) ~ (tmp << 3) ~ (tmp >> 4)) & 0xFFFF
end

local function crc_x25(s, i, j, crc)
  for k = i, j do
    crc = (crc >> 8) ~ CRC_TABLE[(string.byte(s, k) ~ crc) & 0xFF]
  end
  return crc
end

-- the mavlink_message_t string -> six controls, or nil and why
local function decode(msg)
  local size = #msg
  local payload_at, sysid, compid, msgid, seq
  local checksum, magic, len, incompat, compat = string.unpack("<I2BBBB", msg, 1)
  if size == STRUCT_NARROW then
    seq, sysid, compid, msgid = string.unpack("<BBBI3", msg, 7)
    payload_at = 13
  elseif size >= STRUCT_WIDE then
    seq, sysid, compid, msgid = string.unpack("<BI4BI3", msg, 7)
    payload_at = 16
  else
    return nil, "layout"
  end
  if msgid ~= MSG_SET_ACTUATOR_CONTROL_TARGET then
    return nil, "msgid"
  end
  if len > PAYLOAD_LEN or len < 1 then
    return nil, "length"
  end
  -- the checksum is checked here: ArduPilot passes frames with a bad CRC to scripts too
  -- (GCS_MAVLINK::update_receive, MAVLINK_FRAMING_BAD_CRC), with the wire CRC in checksum
  local header
  if magic == 0xFD then
    if (incompat & 0xFE) ~= 0 or sysid > 255 then
      return nil, "flags" -- only MAVLINK_IFLAG_SIGNED is expected from the companion
    end
    header = string.pack("<BBBBBBI3", len, incompat, compat, seq, sysid, compid, msgid)
  elseif magic == 0xFE then
    if len ~= PAYLOAD_LEN then
      return nil, "length" -- MAVLink 1 carries the whole payload
    end
    header = string.pack("<BBBBB", len, seq, sysid, compid, msgid)
  else
    return nil, "magic"
  end
  local crc = crc_x25(header, 1, #header, 0xFFFF)
  crc = crc_x25(msg, payload_at, payload_at + len - 1, crc)
  crc = crc_x25(string.char(CRC_EXTRA_SET_ACTUATOR_CONTROL_TARGET), 1, 1, crc)
  if crc ~= checksum then
    return nil, "crc"
  end
  if sysid ~= companion_sysid or compid ~= companion_compid then
    return nil, "sender"
  end
  -- MAVLink 2 drops trailing zero bytes of the payload: read only len bytes, zeros after
  local payload = string.sub(msg, payload_at, payload_at + len - 1)
    .. string.rep("\0", PAYLOAD_LEN - len)
  local c1, c2, c3, c4, c5, c6, _, _, group, target_sys, target_comp =
    string.unpack("<ffffffffBBB", payload, 9)
  if target_sys ~= own_sysid or (target_comp ~= OWN_COMPID and target_comp ~= 0) then
    return nil, "target"
  end
  if group ~= 0 then
    return nil, "group"
  end
  local controls = {c1, c2, c3, c4, c5, c6}
  for i = 1, 6 do
    local x = controls[i]
    if x ~= x then
      return nil, "nan"
    end
    local lo = IS_THRUST[i] and 0.0 or -1.0
    if x < lo or x > 1.0 then
      return nil, "range"
    end
  end
  return controls
end

-- state
local command = nil          -- last accepted six controls
local command_ms = 0         -- millis of its receipt
local command_chan = 0       -- the companion's MAVLink channel
local rejected = 0           -- rejected commands since boot
local reported_rejected = -1
local last_report_ms = 0
local last_reject_text_ms = nil -- nil: none sent yet
local live = false           -- outputs follow the companion

local function elapsed_ms(now, since)
  return (now - since) & 0xFFFFFFFF -- millis() is a uint32 that wraps after 49.7 days
end

local function drive(controls)
  for i, o in ipairs(outputs) do
    local pwm = controls and to_pwm(controls[i], o) or o.safe
    SRV_Channels:set_output_pwm_chan_timeout(o.chan, pwm, timeout_ms)
    SRV_Channels:set_output_scaled(o.fn, 0) -- the fallback after expiry: see the header
  end
end

-- NAMED_VALUE_INT "DD_REJECT" on the companion's channel: 1 Hz, 10 Hz while it grows
local COUNTER_NAME_10 = COUNTER_NAME .. string.rep("\0", 10 - #COUNTER_NAME) -- char[10]
local function report(now)
  local since = elapsed_ms(now, last_report_ms)
  if since >= REPORT_MS or (rejected ~= reported_rejected and since >= REPORT_MS // 10) then
    -- NAMED_VALUE_INT payload: time_boot_ms u32, value i32, name char[10]
    local payload = string.pack("<I4i4c10", now, rejected, COUNTER_NAME_10)
    mavlink:send_chan(command_chan, MSG_NAMED_VALUE_INT, payload)
    reported_rejected = rejected
    last_report_ms = now
  end
end

mavlink:init(QUEUE_DEPTH, 1)
mavlink:register_rx_msgid(MSG_SET_ACTUATOR_CONTROL_TARGET)
drive(nil)
gcs:send_text(MAV_SEVERITY_INFO, string.format(
  "DD: ready, companion %d/%d, timeout %d ms", companion_sysid, companion_compid, timeout_ms))

local function update()
  local now = millis():toint()
  for _ = 1, QUEUE_DEPTH do
    local msg, chan, stamp = mavlink:receive_chan()
    if msg == nil then
      break
    end
    local controls, why = decode(msg)
    if controls then
      command, command_ms, command_chan = controls, stamp:toint(), chan
    else
      rejected = rejected + 1
      if last_reject_text_ms == nil or elapsed_ms(now, last_reject_text_ms) >= REPORT_MS then
        gcs:send_text(MAV_SEVERITY_WARNING,
                      string.format("DD: rejected %s (%d in all)", why, rejected))
        last_reject_text_ms = now
      end
    end
  end

  local armed = arming:is_armed()
  local fresh = command ~= nil and elapsed_ms(now, command_ms) <= timeout_ms
  local follow = armed and fresh and not SRV_Channels:get_emergency_stop()
  drive(follow and command or nil)
  if follow ~= live then
    live = follow
    if follow then
      gcs:send_text(MAV_SEVERITY_INFO, "DD: outputs follow the companion")
    elseif not armed then
      gcs:send_text(MAV_SEVERITY_INFO, "DD: disarmed, outputs safe")
    elseif not fresh then
      gcs:send_text(MAV_SEVERITY_CRITICAL, "DD: command timeout, outputs safe")
    else
      gcs:send_text(MAV_SEVERITY_CRITICAL, "DD: emergency stop, outputs safe")
    end
  end
  report(now)
  return update, UPDATE_MS
end

return update, UPDATE_MS
