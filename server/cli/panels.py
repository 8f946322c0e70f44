"""Crowdsourcing panels: `perceptlab prolific create|publish|submissions|review|bonus` through
Prolific's API (PROLIFIC_API_TOKEN), and `perceptlab mturk-question`.

What is decided lives in `panels.prolific_plan`, how it is sent in `panels.prolific`; here it
is printed and, with --apply, done.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from perceptlab.server.cli.common import database_session, load


def add_mturk_question(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument("--url", required=True, help="the public base URL, e.g. https://lab.org")
    parser.add_argument("--frame-height", type=int, default=800)
    parser.set_defaults(run=_mturk_question)


def add_prolific(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Prolific's API with the token in PROLIFIC_API_TOKEN (PROLIFIC_API_URL: another "
        "service). review and bonus only print what they would do unless --apply."
    )
    sub = parser.add_subparsers(title="prolific commands")
    create = sub.add_parser("create", help="create a draft study from a design file")
    create.add_argument("file", type=Path, help="the design YAML (recruitment: prolific)")
    create.add_argument("--url", required=True, help="the public base URL, e.g. https://lab.org")
    create.add_argument("--reward", required=True, help="per participant, e.g. 2.50 (currency)")
    create.add_argument("--minutes", type=int, help="estimated minutes (default: from the clips)")
    create.add_argument("--seconds-per-response", type=float, default=4.0)
    create.add_argument("--overhead-minutes", type=float, default=2.0)
    create.add_argument(
        "--devices", default="desktop", help="comma-separated: desktop,tablet,mobile"
    )
    create.add_argument("--dry-run", action="store_true", help="print the request, send nothing")
    create.set_defaults(run=_create)

    publish = sub.add_parser("publish", help="publish a draft study (recruiting starts)")
    publish.add_argument("study", help="the Prolific study id")
    publish.set_defaults(run=_publish)

    listing = sub.add_parser("submissions", help="list a study's submissions")
    listing.add_argument("study", help="the Prolific study id")
    listing.add_argument("--format", choices=["text", "json"], default="text")
    listing.set_defaults(run=_submissions)

    review = sub.add_parser(
        "review", help="approve completed sessions the exclusion rules keep; reject/return others"
    )
    review.add_argument("slug", help="the experiment whose sessions and rules decide")
    review.add_argument("study", help="the Prolific study id")
    review.add_argument("--excluded", choices=["reject", "return"], default="reject")
    review.add_argument("--apply", action="store_true", help="do it (default: print only)")
    review.set_defaults(run=_review)

    bonus = sub.add_parser("bonus", help="pay bonuses: set them up, then pay")
    bonus.add_argument("study", help="the Prolific study id")
    amounts = bonus.add_mutually_exclusive_group(required=True)
    amounts.add_argument("--csv", type=Path, help="participant_id,amount lines")
    amounts.add_argument("--amount", help="this much to every approved participant, e.g. 0.50")
    bonus.add_argument("--apply", action="store_true", help="pay (default: print only)")
    bonus.set_defaults(run=_bonus)


def _mturk_question(args: argparse.Namespace) -> int:
    from perceptlab.server.design.schema import is_slug
    from perceptlab.server.panels.protocols import external_question

    if not is_slug(args.slug):
        raise ValueError(f"slug: '{args.slug}' is not a valid experiment slug")
    if not args.url.startswith(("https://", "http://")):
        raise ValueError("--url must start with https:// (panels embed only https pages)")
    url = f"{args.url.rstrip('/')}/e/{args.slug}"
    sys.stdout.write(external_question(url, args.frame_height))
    return 0


def _api():
    from perceptlab.server.panels.prolific import Prolific

    return Prolific.from_environment()


def _create(args: argparse.Namespace) -> int:
    from perceptlab.server.panels import prolific_plan as plan

    loaded = load(args.file, check_files=False)
    reward = plan.cents(args.reward)
    if args.minutes is not None:
        if args.minutes < 1:
            raise ValueError("--minutes must be at least 1")
        estimate = plan.Estimate(args.minutes, f"{args.minutes} min, as given by --minutes")
    else:
        estimate = plan.estimate_minutes(
            loaded,
            response_seconds=args.seconds_per_response,
            overhead_minutes=args.overhead_minutes,
        )
    devices = [device.strip() for device in args.devices.split(",") if device.strip()]
    payload = plan.draft_study(
        loaded.design, url=args.url, reward_cents=reward, minutes=estimate.minutes, devices=devices
    )
    print(f"estimated time: {estimate.how}")
    print(f"reward: {reward} cents, {plan.per_hour(reward, estimate.minutes)} per hour")
    if args.dry_run:
        print(json.dumps(payload, indent=1))
        print("dry run: nothing was sent")
        return 0
    with _api() as api:
        study = api.create_study(payload)
    print(f"draft study {study['id']} created ({study.get('status', 'UNPUBLISHED')})")
    print(f"publish it with: perceptlab prolific publish {study['id']}")
    return 0


def _publish(args: argparse.Namespace) -> int:
    with _api() as api:
        study = api.publish(args.study)
    print(f"study {args.study}: {study.get('status', 'publishing')}")
    return 0


def _submissions(args: argparse.Namespace) -> int:
    with _api() as api:
        listed = api.submissions(args.study)
    if args.format == "json":
        print(json.dumps(listed, indent=1))
        return 0
    for item in listed:
        code = item.get("study_code") or "-"
        print(f"{item['id']}  {item.get('participant_id')}  {item.get('status'):<16} {code}")
    print(f"{len(listed)} submission(s)")
    return 0


def _review(args: argparse.Namespace) -> int:
    from collections import Counter

    from perceptlab.server.panels import prolific_plan as plan
    from perceptlab.server.review.exclusions import screened_data
    from perceptlab.server.trust.quality import held_back

    with database_session() as session:
        excluded = screened_data(session, args.slug).excluded
        records = plan.panel_records(session, args.slug)
        verdicts = held_back(session, args.slug)
    held = {number: v.reason for number, v in verdicts.items() if not v.approved}
    with _api() as api:
        decisions = plan.decide(
            api.submissions(args.study),
            records,
            excluded,
            args.study,
            excluded_action=args.excluded,
            held=held,
        )
        for decision in decisions:
            number = decision.number
            who = "participant -" if number is None else f"participant {number}"
            tag = f" [{decision.category}]" if decision.category else ""
            line = f"{decision.action:<8} {decision.submission}  {decision.participant}  {who}"
            print(f"{line}: {decision.reason}{tag}")
        counts = Counter(decision.action for decision in decisions)
        summary = ", ".join(f"{counts[a]} {a}" for a in ("approve", "reject", "return", "leave"))
        if not args.apply:
            print(f"dry run ({summary}): nothing was changed; --apply does it")
            return 0
        api.approve([d.submission for d in decisions if d.action == "approve"])
        for decision in decisions:
            if decision.action == "reject":
                message = plan.rejection_message(decision.reason)
                api.reject(decision.submission, message, decision.category)
            elif decision.action == "return":
                api.request_return(decision.submission, [decision.reason])
    print(f"done: {summary}")
    return 0


def _bonus(args: argparse.Namespace) -> int:
    from perceptlab.server.panels import prolific_plan as plan

    sheet = None
    if args.csv is not None:
        try:
            sheet = args.csv.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise ValueError(f"--csv: cannot read {args.csv}: {error}") from None
    with _api() as api:
        listed = api.submissions(args.study)
        if sheet is not None:
            bonuses = plan.read_bonus_csv(sheet)
        else:
            bonuses = plan.flat_bonuses(listed, plan.bonus_amount(args.amount))
            if not bonuses:
                raise ValueError(f"study {args.study} has no approved submission to pay")
        unknown = plan.unknown_bonus_ids(bonuses, listed)
        if unknown:
            raise ValueError(f"not in study {args.study}: {', '.join(unknown[:10])}")
        for participant, amount in bonuses.items():
            print(f"bonus {participant} {amount:.2f}")
        total = sum(bonuses.values())
        if not args.apply:
            print(f"dry run ({len(bonuses)} bonuses, {total:.2f} before fees): nothing was paid")
            return 0
        bulk = api.set_up_bonuses(args.study, bonuses)
        print(
            f"set up {bulk['id']}: amount {bulk.get('amount')}, fees {bulk.get('fees')}, "
            f"vat {bulk.get('vat')}, total {bulk.get('total_amount')} (cents)"
        )
        api.pay_bonuses(bulk["id"])
    print(f"paid: {len(bonuses)} bonuses, {total:.2f} before fees (Prolific pays them shortly)")
    return 0
