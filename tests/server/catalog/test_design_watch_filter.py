"""The design watcher reloads for designs and built clips, not for clips rendered on demand nor
the copies a folder keeps of pinned clips."""

from perceptlab.server.http.design_watch import DesignChanges
from watchfiles import Change


def test_clips_rendered_on_demand_and_temporary_files_cause_no_reload(tmp_path):
    changes = DesignChanges()
    clips = tmp_path / "clips" / "demo"
    assert changes(Change.added, str(tmp_path / "experiments" / "demo.yaml"))
    assert changes(Change.modified, str(clips / "model-9-1.mp4"))  # a clip built offline
    assert not changes(Change.added, str(clips / "adaptive" / "0f3a.mp4"))  # rendered on demand
    assert not changes(Change.added, str(clips / ".model-9-1.3f2a.mp4"))  # a render's temp file
    assert not changes(Change.added, str(clips / ".pinned" / "0f3a.mp4"))  # a pinned clip's copy
