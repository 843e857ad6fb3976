"""Contact specifications: what callers pass as ``contacts`` to the NLP."""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def contact_set(instance, contacts) -> frozenset[tuple[str, int]]:
    """Normalise a contact specification to {(link, payload index)}.

    Accepts an iterable of: ``"link"`` (only with one payload), ``(link, payload)`` with the
    payload's name or index, objects with ``link`` and ``object`` (grasp-file contacts) or
    ``link`` and ``payload`` (coal :class:`~cxopt.sets.contacts.LinkDistance`) attributes.
    """
    names = [p.name for p in instance.payloads]
    if contacts is None:
        return frozenset()
    if isinstance(contacts, str) or not hasattr(contacts, "__iter__"):
        raise InputError(None, "contacts", f"must be a list of links or (link, payload) pairs, got {contacts!r}")
    out = set()
    for c in contacts:
        if isinstance(c, str):
            if len(names) != 1:
                raise InputError(None, "contacts", f"{c!r}: name the payload too, there are {len(names)}")
            link, pay = c, 0
        elif hasattr(c, "link") and hasattr(c, "object"):
            link, pay = c.link, c.object
        elif hasattr(c, "link") and hasattr(c, "payload"):
            link, pay = c.link, c.payload
        else:
            try:
                link, pay = c
            except (TypeError, ValueError):
                raise InputError(None, "contacts", f"cannot read contact {c!r}") from None
        if isinstance(pay, str):
            if pay not in names:
                raise InputError(None, "contacts", f"unknown payload {pay!r} (payloads: {', '.join(names)})")
            pay = names.index(pay)
        if not (isinstance(pay, (int, np.integer)) and 0 <= pay < len(names)):
            raise InputError(None, "contacts", f"bad payload index {pay!r}")
        if link not in instance.hand.contact_links:
            hint = " (a (link, payload) pair goes inside the list)" if link in names else ""
            raise InputError(None, "contacts", f"{link!r} is not a contact link of hand {instance.hand.name} "
                                               f"({', '.join(instance.hand.contact_links)}){hint}")
        out.add((str(link), int(pay)))
    return frozenset(out)
