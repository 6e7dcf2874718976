// The same checks as gcs_tools/gui/forms.py, with the limits the server sent in "hello":
// a form with a non-number or an out-of-range value sends nothing and says why.
export const LIMITS = {};
export const FLOAT32_MAX = 3.4028234663852886e38;
const INT_RANGES = {1: [0, 255], 2: [-128, 127], 3: [0, 65535], 4: [-32768, 32767],
                    5: [0, 4294967295], 6: [-2147483648, 2147483647]};

export function setLimits(limits) { Object.assign(LIMITS, limits || {}); }

// The number in `text`, or throws Error naming the field and the reason.
export function number(field, text, limit) {
  const lim = limit || LIMITS[field];
  const label = lim ? lim.label : field;
  const t = String(text ?? "").trim();
  if (t === "") throw new Error(label + ": a number is needed");
  // Number() accepts "0x10" and "", parseFloat accepts "1abc": require a plain decimal
  if (!/^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(t)) throw new Error(label + ": '" + t + "' is not a number");
  const v = Number(t);
  if (!Number.isFinite(v)) throw new Error(label + ": '" + t + "' is not a finite number");
  if (lim && (v < lim.min || v > lim.max)) throw new Error(label + ": " + v + " is outside " + lim.min + " .. " + lim.max);
  return v;
}

export function paramValue(name, text, paramType) {
  const r = INT_RANGES[paramType];
  if (r) {
    const v = number(name, text, {label: name, min: r[0], max: r[1]});
    if (!Number.isInteger(v)) throw new Error(name + ": " + v + " is not an integer");
    return v;
  }
  return number(name, text, {label: name, min: -FLOAT32_MAX, max: FLOAT32_MAX});
}
