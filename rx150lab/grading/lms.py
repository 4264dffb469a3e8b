"""Who handed in a notebook: the student behind a submitted file, from the LMS's download
naming or a class roster.

Each learning management system names the files of a bulk download its own way:

- **Canvas**: ``lastfirst_userid_submissionid_file.ipynb`` (``_LATE_`` after the name when
  late; a resubmitted file gets ``-1``, ``-2`` before its extension): the number is Canvas's
  user ID, what its gradebook import calls ``ID``;
- **Moodle**: a folder ``Full Name_participantid_assignsubmission_file_`` holding the file, or a
  file ``Full Name_participantid_assignsubmission_file_file.ipynb`` (downloads without folders):
  the participant ID is what Moodle's grading worksheet calls ``Participant N``;
- **Blackboard**: ``Assignment_username_attempt_YYYY-MM-DD-HH-MM-SS_file.ipynb``: the username
  and the attempt's time;
- **Gradescope** ("Export Submissions"): a folder ``submission_<id>`` per submission and, at
  the top, ``submission_metadata.yml`` naming its submitters (``:name:``, ``:sid:``,
  ``:email:``) and when it was made (``:created_at:``).

Anything else is a plain folder: a notebook in a sub-folder belongs to the student that folder
is named after (``alice/lab01.ipynb``), one at the top to its own name. A roster (a CSV with a
student ID column and optionally name and email; ``Roster.load``) turns what the names say
into the student's ID, name and email, and says when a submission matches nobody.
"""

from __future__ import annotations

import csv
import re
import unicodedata
from dataclasses import dataclass, replace
from pathlib import Path

__all__ = ["Identity", "Roster", "RosterError", "identify", "parse_canvas", "parse_moodle",
           "parse_blackboard", "parse_gradescope_metadata", "LMS_NAMES"]

LMS_NAMES = ("auto", "canvas", "moodle", "blackboard", "gradescope", "folder")


@dataclass(frozen=True)
class Identity:
    """The student a submission belongs to, as far as its name (and the roster) tell."""

    student: str            # the key submissions are grouped by: the roster's ID, else the LMS's
    name: str = ""
    email: str = ""
    lms: str = "folder"     # which naming it was read from
    lms_id: str = ""        # Canvas user ID, Moodle participant ID, Blackboard username, ...
    sis_id: str = ""        # the roster's student ID (Canvas's "SIS User ID")
    login: str = ""         # the roster's login (Canvas's "SIS Login ID")
    submitted: str = ""     # when it was submitted, sortable (ISO 8601), when the naming says
    late: bool = False
    on_roster: bool | None = None   # None: no roster given


_CANVAS = re.compile(r"^(?P<name>[a-z][a-z0-9]*?)(?P<late>_LATE)?_(?P<uid>\d+)_(?P<sub>\d+)_"
                     r"(?P<file>.+)$")
_MOODLE = re.compile(r"^(?P<name>.+?)_(?P<pid>\d+)_assignsubmission_(?P<plugin>[a-z]+)_"
                     r"(?P<file>.*)$")
_BLACKBOARD = re.compile(r"^(?P<assignment>.+)_(?P<user>[^_]+)_attempt_"
                         r"(?P<date>\d{4})-(?P<mo>\d\d)-(?P<d>\d\d)-(?P<h>\d\d)-(?P<mi>\d\d)-"
                         r"(?P<s>\d\d)(?:_(?P<file>.+))?$")
_GRADESCOPE_FOLDER = re.compile(r"^submission_(?P<id>\d+)$")


def parse_canvas(relative: str | Path) -> Identity | None:
    """A Canvas download name (the file's own name), or None if it is not one."""
    m = _CANVAS.match(Path(relative).name)
    if m is None:
        return None
    return Identity(student=m["uid"], name=m["name"], lms="canvas", lms_id=m["uid"],
                    submitted=f"{int(m['sub']):020d}", late=bool(m["late"]))


def parse_moodle(relative: str | Path) -> Identity | None:
    """A Moodle download name (the folder ``..._assignsubmission_file_`` or the file)."""
    for part in Path(relative).parts:
        m = _MOODLE.match(part)
        if m is not None:
            return Identity(student=m["pid"], name=m["name"].strip(), lms="moodle",
                            lms_id=m["pid"])
    return None


def parse_blackboard(relative: str | Path) -> Identity | None:
    """A Blackboard download name (``Assignment_user_attempt_date_file``)."""
    m = _BLACKBOARD.match(Path(relative).name)
    if m is None:
        return None
    when = f"{m['date']}-{m['mo']}-{m['d']}T{m['h']}:{m['mi']}:{m['s']}"
    return Identity(student=m["user"], lms="blackboard", lms_id=m["user"], login=m["user"],
                    submitted=when)


def _scalar(text: str) -> str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1].replace("''", "'") if text[0] == "'" else text[1:-1]
    return text


def parse_gradescope_metadata(text: str) -> dict[str, Identity]:
    """``submission_metadata.yml`` of a Gradescope export: {folder: the first submitter}.

    Read line by line (the file is Ruby-flavoured YAML of a fixed shape: a top-level key per
    submission folder, ``:submitters:`` a list of ``:name:`` / ``:sid:`` / ``:email:``), so no
    YAML library is needed; a group submission is credited to its first submitter."""
    found: dict[str, Identity] = {}
    folder, fields, created, in_submitters, submitter_seen = None, {}, "", False, 0

    def close():
        if folder is not None and (fields or created):
            sid = fields.get("sid", "")
            found[folder] = Identity(student=sid or fields.get("email", "") or folder,
                                     name=fields.get("name", ""), email=fields.get("email", ""),
                                     lms="gradescope", lms_id=folder, sis_id=sid,
                                     submitted=created)

    for raw in text.splitlines():
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        indent = len(raw) - len(raw.lstrip())
        line = raw.strip()
        if indent == 0 and line.endswith(":"):
            close()
            folder, fields, created, in_submitters, submitter_seen = line[:-1], {}, "", False, 0
            continue
        if folder is None:
            continue
        if line.startswith("- "):
            submitter_seen += 1
            line = line[2:].strip()
        key, _, value = line.partition(":")
        if key == "" and value:    # ":name: x" -> key "name"
            key, _, value = value.partition(":")
        key, value = key.strip(), _scalar(value)
        if key == "submitters":
            in_submitters = True
        elif key == "created_at":
            created = value.replace(" ", "T", 1)
            in_submitters = False
        elif in_submitters and submitter_seen == 1 and key in ("name", "sid", "email"):
            fields[key] = value
        elif indent <= 2 and key not in ("name", "sid", "email"):
            in_submitters = False
    close()
    return found


def _folder_identity(relative: Path) -> Identity:
    owner = relative.parts[0] if len(relative.parts) > 1 else relative.stem
    return Identity(student=owner, name="", lms="folder", lms_id=owner)


def identify(relative: str | Path, lms: str = "auto",
             gradescope: dict[str, Identity] | None = None) -> Identity:
    """The identity a submission's path (relative to the folder given) says, read as ``lms``
    ("auto": the first naming that fits: Gradescope's folders, Canvas, Moodle, Blackboard)."""
    relative = Path(relative)
    if lms not in LMS_NAMES:
        raise ValueError(f"unknown LMS naming {lms!r}: use one of {', '.join(LMS_NAMES)}")
    if lms in ("auto", "gradescope") and gradescope:
        for part in relative.parts:
            if _GRADESCOPE_FOLDER.match(part) and part in gradescope:
                return gradescope[part]
    parsers = {"canvas": parse_canvas, "moodle": parse_moodle, "blackboard": parse_blackboard}
    for name in (parsers if lms == "auto" else [lms] if lms in parsers else []):
        found = parsers[name](relative)
        if found is not None:
            return found
    return _folder_identity(relative)


def _key(text: str) -> str:
    """Names and IDs compared without case, accents, spaces or punctuation."""
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode()
    return re.sub(r"[^a-z0-9@.]", "", text.lower())


class RosterError(ValueError):
    """A roster file that cannot be used (missing, no ID column, ...)."""


_ID_COLUMNS = ("student id", "student_id", "studentid", "sid", "sis user id", "id number",
               "idnumber", "id", "user id", "username", "login", "sis login id")
_NAME_COLUMNS = ("name", "full name", "student name", "student")
_EMAIL_COLUMNS = ("email", "email address", "e-mail", "mail")
_LMS_ID_COLUMNS = ("canvas id", "canvas user id", "id", "user id", "participant", "identifier",
                   "participant id", "username", "login", "sis login id")


class Roster:
    """A class list: one row per student, matched to what the submissions' names say."""

    def __init__(self, rows: list[dict[str, str]], source: str = "roster"):
        self.source = source
        self.students: list[Identity] = []
        self._index: dict[str, Identity] = {}
        if not rows:
            raise RosterError(f"{source}: no students in it")
        columns = {c.strip().lower(): c for c in rows[0]}

        def pick(names):
            return next((columns[n] for n in names if n in columns), None)

        id_col = pick(_ID_COLUMNS)
        if id_col is None:
            raise RosterError(f"{source}: no student ID column; name one of "
                              f"'student id', 'sid', 'id', 'username' (found: "
                              f"{', '.join(rows[0]) or 'nothing'})")
        name_col, email_col = pick(_NAME_COLUMNS), pick(_EMAIL_COLUMNS)
        first, last = pick(("first name", "first", "given name")), pick(
            ("last name", "last", "surname", "family name"))
        extra = [columns[c] for c in _LMS_ID_COLUMNS if c in columns and columns[c] != id_col]
        login_col = pick(("sis login id", "login", "username"))
        for row in rows:
            sid = (row.get(id_col) or "").strip()
            if not sid:
                continue
            name = (row.get(name_col) or "").strip() if name_col else ""
            if not name and (first or last):
                name = " ".join(p for p in ((row.get(first) or "").strip() if first else "",
                                            (row.get(last) or "").strip() if last else "") if p)
            person = Identity(student=sid, name=name,
                              email=(row.get(email_col) or "").strip() if email_col else "",
                              lms="roster", sis_id=sid,
                              login=(row.get(login_col) or "").strip() if login_col else "",
                              on_roster=True)
            self.students.append(person)
            keys = [sid, person.email, person.login, name]
            if first and last:   # Canvas's "lastfirst"
                keys.append((row.get(last) or "") + (row.get(first) or ""))
            words = name.split()
            if len(words) > 1:
                keys.append(words[-1] + "".join(words[:-1]))
            keys += [(row.get(c) or "").replace("Participant", "") for c in extra]
            for k in keys:
                if _key(k):
                    self._index.setdefault(_key(k), person)

    @classmethod
    def load(cls, path: str | Path) -> Roster:
        """Read a roster CSV (UTF-8, a header row; Excel's BOM is fine)."""
        path = Path(path)
        try:
            with open(path, newline="", encoding="utf-8-sig") as f:
                rows = list(csv.DictReader(f))
        except OSError as exc:
            raise RosterError(f"--roster {path}: {exc.strerror or exc}") from None
        except (UnicodeDecodeError, csv.Error) as exc:
            raise RosterError(f"--roster {path}: not a UTF-8 CSV file ({exc})") from None
        return cls(rows, str(path))

    def match(self, found: Identity) -> Identity:
        """``found`` with the roster's ID, name and email when a student matches (by the LMS
        ID, email, login, or name), else ``found`` marked as not on the roster."""
        for k in (found.lms_id, found.sis_id, found.email, found.login, found.name,
                  found.student):
            person = self._index.get(_key(k)) if _key(k) else None
            if person is not None:
                return replace(found, student=person.student, name=person.name or found.name,
                               email=person.email or found.email, sis_id=person.sis_id,
                               login=person.login or found.login, on_roster=True)
        return replace(found, on_roster=False)

    def missing(self, seen: set[str]) -> list[Identity]:
        """The roster's students with no submission among ``seen`` (student keys)."""
        return [p for p in self.students if p.student not in seen]
