// Attitude indicator: sky and ground turned by the roll and moved by the pitch, the setpoint as a
// second (dashed) horizon line, and the heading underneath.
const PX_PER_DEG = 3;

export function drawAttitude(canvas, att, sp) {
  const ctx = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, cx = w / 2, cy = h / 2;
  ctx.save();
  ctx.clearRect(0, 0, w, h);
  ctx.beginPath(); ctx.arc(cx, cy, w / 2 - 2, 0, 2 * Math.PI); ctx.clip();
  const roll = att ? att.roll_deg : 0, pitch = att ? att.pitch_deg : 0;
  ctx.translate(cx, cy);
  ctx.rotate(-roll * Math.PI / 180);
  ctx.translate(0, pitch * PX_PER_DEG);
  ctx.fillStyle = "#3a7bd5"; ctx.fillRect(-w, -2 * h, 2 * w, 2 * h);
  ctx.fillStyle = "#8b5a2b"; ctx.fillRect(-w, 0, 2 * w, 2 * h);
  ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(-w, 0); ctx.lineTo(w, 0); ctx.stroke();
  ctx.lineWidth = 1; ctx.fillStyle = "#fff"; ctx.font = "10px sans-serif";
  for (let p = -30; p <= 30; p += 10) {
    if (p === 0) continue;
    const y = -p * PX_PER_DEG;
    ctx.beginPath(); ctx.moveTo(-25, y); ctx.lineTo(25, y); ctx.stroke();
    ctx.fillText(String(p), 28, y + 3);
  }
  ctx.restore();
  ctx.save();
  ctx.translate(cx, cy);
  if (sp && sp.roll_deg !== null && sp.roll_deg !== undefined) {     // the desired attitude
    ctx.save();
    ctx.rotate(-(sp.roll_deg) * Math.PI / 180);
    ctx.translate(0, ((sp.pitch_deg || 0) - pitch) * PX_PER_DEG);
    ctx.setLineDash([6, 4]); ctx.strokeStyle = "#ff0"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(-60, 0); ctx.lineTo(60, 0); ctx.stroke();
    ctx.restore();
  }
  ctx.strokeStyle = "#ffb000"; ctx.lineWidth = 4;                 // the helicopter
  ctx.beginPath(); ctx.moveTo(-50, 0); ctx.lineTo(-15, 0); ctx.lineTo(0, 10); ctx.lineTo(15, 0); ctx.lineTo(50, 0);
  ctx.stroke();
  ctx.restore();
  ctx.fillStyle = "#000"; ctx.fillRect(0, h - 22, w, 22);
  ctx.fillStyle = "#fff"; ctx.font = "14px monospace"; ctx.textAlign = "center";
  const yaw = att ? ((att.yaw_deg % 360) + 360) % 360 : null;
  ctx.fillText(yaw === null ? "heading -" : "heading " + yaw.toFixed(1) + "\u00b0", cx, h - 6);
  ctx.textAlign = "left";
}
