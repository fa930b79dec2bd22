"""The participant path's hottest lookups, compiled to SQL once per thread and run again with each request's values.

Django builds and compiles a queryset anew every time it runs one. For the lookups every participant request makes
(the participant with their study, the trial with its stimulus) that costs several times running the SQL
(bench/requests.py), so a Lookup compiles its queryset once, runs the same SQL with other values, and builds the
instances as the queryset would (select_related, deferred fields and annotations included). It relies on how Django
5.2's compiler hands rows to model instances (django.db.models.query.ModelIterable); tests/studyapp/test_lookups.py
compares every lookup with its queryset.
"""
import threading

from django.db import connections
from django.db.models.query import get_related_populators  # type: ignore[attr-defined]  # not in the stubs


class Lookup:
    def __init__(self, queryset, *placeholders):
        """``queryset(*values)``: the QuerySet for these values, of one row at most (sliced ``[:1]``), each value
        compared as it is (no lookup that transforms it, such as ``__icontains``). ``placeholders``: a value of each
        one's type that no real lookup uses, to find where each value sits among the SQL's parameters."""
        self.queryset, self.placeholders = queryset, placeholders
        self.local = threading.local()  # a connection, and so a compiler, is its thread's

    def first(self, *values):
        """The instance these values select, or None."""
        for value, placeholder in zip(values, self.placeholders, strict=True):
            if type(value) is not type(placeholder):
                raise TypeError(f"a lookup takes a {type(placeholder).__name__}, not {value!r}")
        compiled = self._compiled()
        params = list(compiled.params)
        for position, value in zip(compiled.positions, values):
            params[position] = value
        with compiled.connection.cursor() as cursor:
            cursor.execute(compiled.sql, params)
            row = cursor.fetchone()
        if row is None:
            return None
        if compiled.converters:
            row = next(compiled.compiler.apply_converters([row], compiled.converters))
        instance = compiled.model.from_db(compiled.db, compiled.init_list, row[compiled.start:compiled.end])
        for populator in compiled.populators:
            populator.populate(row, instance)
        for name, column in compiled.annotations:
            setattr(instance, name, row[column])
        return instance

    def _compiled(self):
        compiled = getattr(self.local, "compiled", None)
        if compiled is None or compiled.connection is not connections[compiled.db]:  # first use in this thread
            compiled = self.local.compiled = _Compiled(self.queryset(*self.placeholders), self.placeholders)
        return compiled


class _Compiled:
    def __init__(self, queryset, placeholders):
        self.db = queryset.db
        self.connection = connections[self.db]
        self.compiler = queryset.query.get_compiler(using=self.db)
        self.sql, params = self.compiler.as_sql()
        self.params = tuple(params)
        self.positions = []
        for placeholder in placeholders:
            found = [k for k, param in enumerate(self.params) if param == placeholder]
            if len(found) != 1:
                raise ValueError(f"the placeholder {placeholder!r} is {len(found)} times among the query's "
                                 f"parameters {self.params!r}, not once")
            self.positions.append(found[0])
        select, klass_info = self.compiler.select, self.compiler.klass_info
        self.converters = self.compiler.get_converters([s[0] for s in select[:self.compiler.col_count]])
        self.model = klass_info["model"]
        self.start, self.end = klass_info["select_fields"][0], klass_info["select_fields"][-1] + 1
        self.init_list = [s[0].target.attname for s in select[self.start:self.end]]
        self.populators = get_related_populators(klass_info, select, self.db)
        self.annotations = tuple(self.compiler.annotation_col_map.items())
