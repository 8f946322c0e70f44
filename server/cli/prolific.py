"""`perceptlab prolific create|publish|submissions|review|bonus`: what each command does.

The parser is in `cli.py`; these run when a command does, so `perceptlab --help` imports
nothing of this. What is decided lives in `study.prolific_plan`, how it is sent in
`study.prolific`; here it is printed and, with --apply, done.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

from perceptlab.server.config import get_settings
from perceptlab.server.design.loading import load_design
from perceptlab.server.panels import prolific_plan as plan
from perceptlab.server.panels.prolific import Prolific


def _api():
    return Prolific.from_environment()


def create(args: argparse.Namespace) -> int:
    loaded = load_design(args.file, check_files=False)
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


def publish(args: argparse.Namespace) -> int:
    with _api() as api:
        study = api.publish(args.study)
    print(f"study {args.study}: {study.get('status', 'publishing')}")
    return 0


def submissions(args: argparse.Namespace) -> int:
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


def review(args: argparse.Namespace) -> int:
    from perceptlab.server.review.exclusions import screened_data  # pandas: only when reviewing
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    with make_sessionmaker(make_engine(get_settings().database_url))() as session:
        excluded = screened_data(session, args.slug).excluded
        records = plan.panel_records(session, args.slug)
    with _api() as api:
        decisions = plan.decide(
            api.submissions(args.study),
            records,
            excluded,
            args.study,
            excluded_action=args.excluded,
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


def bonus(args: argparse.Namespace) -> int:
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
