"""48 rounds of one page with one IntegerField: the rating of a trial (bench/peers.py)."""

from otree.api import BaseConstants, BaseGroup, BasePlayer, BaseSubsession, Page, models

doc = "A rating per round, as a perceptual rating experiment's trial."


class C(BaseConstants):
    NAME_IN_URL = "ratings"
    PLAYERS_PER_GROUP = None
    NUM_ROUNDS = 48


class Subsession(BaseSubsession):
    pass


class Group(BaseGroup):
    pass


class Player(BasePlayer):
    rating = models.IntegerField(min=0, max=100)


class Rate(Page):
    form_model = "player"
    form_fields = ["rating"]


page_sequence = [Rate]
