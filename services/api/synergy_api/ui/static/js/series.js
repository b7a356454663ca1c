// A job's series followed from where the page last was (`?since=`): every point once, in
// order, polled through the request queue with If-None-Match until the job finishes.

import { get, sleep, whenVisible } from "./api.js";
import { FINISHED } from "./dom.js";

const EVERY_MS = 2000;

export class Series {
  constructor(jobId, onPoints) {
    this.jobId = jobId;
    this.onPoints = onPoints;
    this.next = 0;
    this.points = [];
    this.running = false;
    this.done = false;
  }

  async fetch() {
    for (;;) {
      const r = await get(`/jobs/${this.jobId}/series?since=${this.next}`, { conditional: true });
      const fresh = r.data.items.filter((p) => p.seq > this.next);
      if (!fresh.length) return;
      this.next = r.data.next;
      this.points.push(...fresh);
      this.onPoints(fresh, this.points);
    }
  }

  // Poll while `status()` says the job runs; one last fetch after it finished.
  async follow(status) {
    if (this.running) return;
    this.running = true;
    try {
      while (!FINISHED.includes(status())) {
        await this.fetch();
        await sleep(EVERY_MS);
        await whenVisible();
      }
      if (!this.done) {
        this.done = true;
        await this.fetch();
      }
    } finally {
      this.running = false;
    }
  }
}
