"""How the live source matches a video frame to its metadata (web/sources/live.js): the server
sends a frame's metadata before the frame, but on two paths (the data channel and the video track),
so a busy server or page can deliver it after the video has moved on. Such a frame is late; one
whose metadata never comes is dropped. Driven in the page with a scripted code reader, so every
order of arrival is exact."""

from srssis.bench.client import open_client

# frame(seq): the video shows the frame coded seq and calls back; shows(seq): it shows it, its
# callback still to come (a busy page); meta(seq): the frame's metadata arrives
ARRIVALS = """async (events) => {
    const { LiveSampleSource } = await import('/web/sources/live.js');
    const protocol = window.srssis.app.protocol;
    let shown = null;
    const codePass = { codes: 2 ** 16, colourError: null, read: () => shown };
    const source = new LiveSampleSource({ protocol, codePass, renderer: null, onFrame: () => {} });
    source.texture = {};  // no video element: the code reader says which frame is shown
    source.video = { requestVideoFrameCallback: () => {} };
    const meta = { render_ms: 1 };
    for (const [what, seq] of events) {
        if (what === 'frame') { shown = seq; source.onVideoFrame(); }
        else if (what === 'shows') shown = seq;
        else source.onChannelMessage(JSON.stringify({ type: 'frame', seq, pose_seq: 0, pose_t: null, meta, bytes: 1, kbps: 1, converged: false }));
    }
    return source.stats;
}"""


def _stats(page, events):
    return page.evaluate(ARRIVALS, [list(e) for e in events])


def test_frames_whose_metadata_comes_first_are_all_matched(page, server):
    open_client(page, server, scene="cornell", width=64, height=48)
    stats = _stats(page, [("meta", 0), ("frame", 0), ("meta", 1), ("frame", 1), ("meta", 2), ("frame", 2)])
    assert (stats["framesMatched"], stats["framesLate"], stats["framesDropped"]) == (3, 0, 0)


def test_metadata_a_little_after_its_frame_still_matches_it(page, server):
    open_client(page, server, scene="cornell", width=64, height=48)
    stats = _stats(page, [("frame", 0), ("meta", 0), ("frame", 1), ("meta", 1)])
    assert (stats["framesMatched"], stats["framesLate"], stats["framesDropped"]) == (2, 0, 0)


def test_metadata_after_the_next_frame_counts_its_frame_late_not_dropped(page, server):
    open_client(page, server, scene="cornell", width=64, height=48)
    stats = _stats(page, [("meta", 0), ("frame", 0), ("frame", 1), ("frame", 2), ("meta", 1), ("meta", 2)])
    assert (stats["framesMatched"], stats["framesLate"], stats["framesDropped"]) == (2, 1, 0)
    assert stats["framesSkipped"] == 1  # frame 1 was never applied


def test_metadata_that_never_comes_counts_its_frame_dropped(page, server):
    open_client(page, server, scene="cornell", width=64, height=48)
    stats = _stats(page, [("meta", 0), ("frame", 0), ("frame", 1), ("meta", 2), ("frame", 2)])
    assert (stats["framesMatched"], stats["framesLate"], stats["framesDropped"]) == (2, 0, 1)


def test_a_frame_shown_before_its_callback_is_not_counted_twice(page, server):
    """Frame 0's metadata comes once the video already shows frame 1, whose callback is to come:
    frame 0 is late, and frame 1, matched when its own metadata comes, is no loss."""
    open_client(page, server, scene="cornell", width=64, height=48)
    stats = _stats(page, [("frame", 0), ("shows", 1), ("meta", 0), ("frame", 1), ("meta", 1)])
    assert (stats["framesMatched"], stats["framesLate"], stats["framesDropped"]) == (1, 1, 0)


def test_an_overtaken_frame_whose_metadata_may_still_come_is_not_counted_dropped(page, server):
    """Frame 1's metadata has not come, nor has any later frame's: it may yet (it is late then)."""
    open_client(page, server, scene="cornell", width=64, height=48)
    stats = _stats(page, [("meta", 0), ("frame", 0), ("frame", 1), ("frame", 2)])
    assert (stats["framesMatched"], stats["framesLate"], stats["framesDropped"]) == (1, 0, 0)
