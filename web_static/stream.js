// Live side of docs/api.md: one WebSocket per open job (/ws/jobs/{id}), reconnecting with backoff,
// and the canvases that JPEG frames are drawn into.
import { jobSocketUrl } from './api.js';

const decoder = new TextDecoder();

/** Splits a binary frame message: byte 0 = header length H, bytes 1..H JSON header, rest JPEG. */
export function parseFrame(buffer) {
  const bytes = new Uint8Array(buffer);
  const h = bytes[0];
  if (bytes.length < 1 + h) throw new Error('short frame message');
  const header = JSON.parse(decoder.decode(bytes.subarray(1, 1 + h)));
  return { header, jpeg: bytes.subarray(1 + h) };
}

/**
 * A job's WebSocket. Calls handlers.onText(msg) for JSON text messages, handlers.onFrame(header, jpeg)
 * for frames and handlers.onStatus('open' | 'closed' | 'reconnecting') on changes. After an
 * unexpected close it reconnects with exponential backoff, unless shouldReconnect() says no
 * (the job has finished and the server closed the stream for good).
 */
export class JobStream {
  constructor(jobId, handlers, shouldReconnect = () => true) {
    this.jobId = jobId;
    this.handlers = handlers;
    this.shouldReconnect = shouldReconnect;
    this.ws = null;
    this.closed = false;
    this.delay = 500;
    this.timer = null;
    this.connect();
  }

  connect() {
    if (this.closed) return;
    const ws = new WebSocket(jobSocketUrl(this.jobId));
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onopen = () => {
      this.delay = 500;
      this.handlers.onStatus?.('open');
    };
    ws.onmessage = (ev) => {
      if (typeof ev.data === 'string') {
        let msg;
        try { msg = JSON.parse(ev.data); } catch { return; }
        this.handlers.onText?.(msg);
      } else {
        let frame;
        try { frame = parseFrame(ev.data); } catch { return; }
        this.handlers.onFrame?.(frame.header, frame.jpeg);
      }
    };
    ws.onclose = () => {
      if (this.ws !== ws || this.closed) return;
      this.ws = null;
      if (!this.shouldReconnect()) {
        this.handlers.onStatus?.('closed');
        return;
      }
      this.handlers.onStatus?.('reconnecting');
      this.timer = setTimeout(() => {
        if (this.shouldReconnect()) this.connect();
        else this.handlers.onStatus?.('closed');
      }, this.delay);
      this.delay = Math.min(this.delay * 2, 10000);
    };
  }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    if (this.ws) {
      const ws = this.ws;
      this.ws = null;
      ws.onclose = ws.onmessage = ws.onopen = null;
      ws.close();
    }
  }
}

/**
 * Draws one stream into a canvas of fixed CSS size: the backing store follows the CSS box (times the
 * device pixel ratio), the frame is fitted inside keeping its aspect ratio. Decoding is
 * latest-wins: while one JPEG decodes, newer ones replace the pending one, so a burst of frames never
 * queues up behind a slow decoder.
 */
export class FrameView {
  constructor(canvas, { smooth = true } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.smooth = smooth;
    this.bitmap = null;
    this.pending = null;
    this.decoding = false;
    this.frames = 0;
    this.header = null;
    this.resizeObserver = new ResizeObserver(() => this.resize());
    this.resizeObserver.observe(canvas);
    this.resize();
  }

  resize() {
    const r = this.canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(r.width * dpr));
    const h = Math.max(1, Math.round(r.height * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
      this.draw();
    }
  }

  push(header, jpeg) {
    this.pending = { header, jpeg };
    if (!this.decoding) this.decodeNext();
  }

  async decodeNext() {
    const next = this.pending;
    if (!next) return;
    this.pending = null;
    this.decoding = true;
    try {
      const bitmap = await createImageBitmap(new Blob([next.jpeg], { type: 'image/jpeg' }));
      if (this.bitmap) this.bitmap.close();
      this.bitmap = bitmap;
      this.header = next.header;
      this.frames++;
      this.draw();
    } catch {
      // A corrupt JPEG costs one frame, nothing more.
    } finally {
      this.decoding = false;
    }
    if (this.pending) this.decodeNext();
  }

  draw() {
    const { canvas, ctx, bitmap } = this;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    if (!bitmap) return;
    const scale = Math.min(canvas.width / bitmap.width, canvas.height / bitmap.height);
    const w = Math.round(bitmap.width * scale);
    const h = Math.round(bitmap.height * scale);
    ctx.imageSmoothingEnabled = this.smooth;
    ctx.imageSmoothingQuality = 'high';
    ctx.drawImage(bitmap, Math.floor((canvas.width - w) / 2), Math.floor((canvas.height - h) / 2), w, h);
  }

  clear() {
    if (this.bitmap) this.bitmap.close();
    this.bitmap = null;
    this.pending = null;
    this.header = null;
    this.frames = 0;
    this.draw();
  }

  dispose() {
    this.resizeObserver.disconnect();
    this.clear();
  }
}
